#Orchestration of the stages : the demo chain(and later the one - command run).
studio4d_add_library(
    NAME pipeline SRCS demo.cc PUBLIC_DEPS studio4d::core studio4d::synth studio4d::eval
        PRIVATE_DEPS studio4d::calib studio4d::segment studio4d::hull studio4d::capture
            studio4d::mesh nlohmann_json::nlohmann_json)
