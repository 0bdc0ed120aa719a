// `studio4d view`: serves a result folder and the web viewer over HTTP, so
// the 4D sequence plays in a browser (view/server.h has the rules).
#include <cstdio>
#include <filesystem>
#include <system_error>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/view/server.h"

namespace studio4d::cli {

int RunView(int argc, char** argv) {
  CLI::App app(
      "Serve a result folder (sequence.json, meshes/*.glb, report.html) and the "
      "free-viewpoint web viewer; open the printed URL in a browser. Ctrl-C stops.",
      "view");
  std::string result_dir;
  view::ViewServerOptions options;
  app.add_option("RESULT_DIR", result_dir, "result folder of a run (holds sequence.json)")
      ->required();
  app.add_option("--port", options.port, "TCP port (0: any free port)")
      ->capture_default_str();
  app.add_option("--host", options.host,
                 "address to listen on; the default is reachable from this machine only")
      ->capture_default_str();
  app.add_flag("--log-requests", options.log_requests, "log every request");
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  options.result_dir = result_dir;
  // The folder first: a wrong path is the likelier mistake than a missing build.
  std::error_code error;
  if (!std::filesystem::is_directory(result_dir, error)) {
    ThrowInputError("result folder {} not found; pass the --out folder of a run",
                    result_dir);
  }
  options.viewer_dir = view::FindViewerDir();
  view::ViewServer server(options);
  if (!view::IsLoopback(options.host)) {
    spdlog::warn("listening on {}: other machines on the network can read {}",
                 options.host, result_dir);
  }
  // stdout, flushed: scripts (and the browser tests) read the URL from here.
  std::printf("studio4d view: serving %s at %s\n", result_dir.c_str(),
              server.url().c_str());
  std::fflush(stdout);
  server.Run();
  return 0;
}

}  // namespace studio4d::cli
