# view: the HTTP server behind `studio4d view` (viewer files + a result folder)
# and the scene export of `studio4d compose`.
find_package(PkgConfig REQUIRED)
# Debian builds cpp-httplib as a shared library with OpenSSL, zlib and brotli
# enabled; its .pc file carries the matching defines, which the header needs.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

studio4d_add_library(NAME view
  SRCS static_files.cc live_feed.cc server.cc compose.cc
  PUBLIC_DEPS studio4d::core
  PRIVATE_DEPS studio4d::mesh PkgConfig::HTTPLIB spdlog::spdlog Threads::Threads
               nlohmann_json::nlohmann_json
)
# Where the build puts the viewer's bundle (viewer/CMakeLists.txt), so that
# the binary finds it without being installed. On server.cc alone: the
# build's path in a compile command makes a clone elsewhere miss ccache.
set_source_files_properties(server.cc PROPERTIES COMPILE_DEFINITIONS
  STUDIO4D_VIEWER_BUILD_DIR="${CMAKE_BINARY_DIR}/share/studio4d/viewer")

studio4d_add_test(view static_files_test DEPS studio4d::view)
studio4d_add_test(view live_feed_test DEPS studio4d::view Threads::Threads)
studio4d_add_test(view server_test DEPS studio4d::view Threads::Threads)
studio4d_add_test(view compose_test DEPS studio4d::view studio4d::mesh nlohmann_json::nlohmann_json)
