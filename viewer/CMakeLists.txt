# viewer/: the web viewer, bundled by esbuild from npm packages pinned in
# package-lock.json, into ${CMAKE_BINARY_DIR}/share/studio4d/viewer (the
# install layout, so `studio4d view` finds it relative to its binary in the
# build tree and in an install alike), and its tests (node unit tests, headless Chromium).
find_program(NODE_EXECUTABLE node)
find_program(NPM_EXECUTABLE npm)
if(NOT NODE_EXECUTABLE OR NOT NPM_EXECUTABLE)
  message(WARNING "node/npm not found: the web viewer is not built and `studio4d view` "
                  "will say so (scripts/install-deps.sh installs them)")
  return()
endif()

set(viewer_src ${CMAKE_CURRENT_SOURCE_DIR})
set(viewer_out ${CMAKE_BINARY_DIR}/share/studio4d/viewer)
set(npm_stamp ${viewer_src}/node_modules/.package-lock.json)

# npm ci installs exactly the lock file; --prefer-offline takes packages from
# npm's cache when they are there, so only the first build needs the registry.
# The touch gives Ninja a fresh output even when npm keeps the file's date.
add_custom_command(
  OUTPUT ${npm_stamp}
  COMMAND ${NPM_EXECUTABLE} ci --prefer-offline --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${npm_stamp}
  WORKING_DIRECTORY ${viewer_src}
  DEPENDS ${viewer_src}/package.json ${viewer_src}/package-lock.json
  COMMENT "viewer: npm ci (packages from package-lock.json)"
  VERBATIM)

file(GLOB viewer_sources CONFIGURE_DEPENDS ${viewer_src}/src/*.js)
add_custom_command(
  OUTPUT ${viewer_out}/main.js ${viewer_out}/index.html ${viewer_out}/style.css
  COMMAND ${NODE_EXECUTABLE} ${viewer_src}/build.mjs ${viewer_out}
  WORKING_DIRECTORY ${viewer_src}
  DEPENDS ${npm_stamp} ${viewer_src}/build.mjs ${viewer_src}/index.html
          ${viewer_src}/style.css ${viewer_sources}
  COMMENT "viewer: esbuild bundle -> ${viewer_out}"
  VERBATIM)
add_custom_target(viewer ALL
  DEPENDS ${viewer_out}/main.js ${viewer_out}/index.html ${viewer_out}/style.css)

if(STUDIO4D_BUILD_TESTS AND TARGET studio4d)
  add_test(NAME viewer/camera_k_test
    COMMAND ${NODE_EXECUTABLE} --test ${viewer_src}/test/camera_k.test.mjs
    WORKING_DIRECTORY ${viewer_src})
  add_test(NAME viewer/browser_test
    COMMAND ${CMAKE_COMMAND} -E env STUDIO4D=$<TARGET_FILE:studio4d>
            STUDIO4D_VIEWER_DIR=${viewer_out} NODE=${NODE_EXECUTABLE}
            bash ${viewer_src}/test/browser_test.sh)
  set_tests_properties(viewer/browser_test PROPERTIES TIMEOUT 300 LABELS browser)
  add_test(NAME viewer/live_browser_test
    COMMAND ${CMAKE_COMMAND} -E env STUDIO4D=$<TARGET_FILE:studio4d>
            STUDIO4D_VIEWER_DIR=${viewer_out} NODE=${NODE_EXECUTABLE}
            bash ${viewer_src}/test/live_browser_test.sh)
  set_tests_properties(viewer/live_browser_test PROPERTIES TIMEOUT 300 LABELS browser)
endif()
