#Quality figures against ground truth : surface distances, calibration error.
studio4d_add_library(NAME eval SRCS mesh_distance.cc rig_error.cc PUBLIC_DEPS
                         studio4d::core studio4d::mesh PRIVATE_DEPS TBB::tbb)
    studio4d_add_test(eval mesh_distance_test DEPS studio4d::eval)
        studio4d_add_test(eval rig_error_test DEPS studio4d::eval)
