// The HTTP server of `studio4d view`: the web viewer's files at "/" and one
// result folder at "/result/", nothing else.
//
// Files are read from disk on every request and sent with "no-store", so a
// folder that a run is still writing (sequence.json growing, new GLBs) is
// seen as it is now. Requests that try to leave either folder get 403, missing
// files 404, malformed requests 400 (cpp-httplib); none of them stops the
// server. It listens on loopback unless told otherwise.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace studio4d::view {

struct ViewServerOptions {
  // The result folder to serve (sequence.json, meshes/, report.html, ...).
  std::filesystem::path result_dir;
  // The viewer's built files (index.html, main.js, ...); see FindViewerDir.
  std::filesystem::path viewer_dir;
  // Address to listen on (default 127.0.0.1: not reachable from other machines).
  std::string host = "127.0.0.1";
  // TCP port; 0 picks a free one (default 8080).
  int port = 8080;
  // Log every request at info level instead of debug (default false).
  bool log_requests = false;
  // InputError naming the field: missing folders, no index.html, bad port.
  void Check() const;
};

class ViewServer {
 public:
  // Checks the options and binds the port; InputError when it is taken.
  explicit ViewServer(const ViewServerOptions& options);
  ~ViewServer();
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  // The bound port (the chosen one when options.port was 0).
  int port() const;
  // http://HOST:PORT/ as a browser should open it.
  std::string url() const;
  // Serves until Stop(), called from another thread once serving has begun.
  void Run();
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The folder holding the built viewer: $STUDIO4D_VIEWER_DIR if set, else the
// first of <exe>/../share/studio4d/viewer (where the build puts it, beside
// bin/, as an install would) and the one this binary was built with that
// holds index.html and main.js. InputError saying how to build it when none
// does.
std::filesystem::path FindViewerDir();

// Whether `host` is a loopback address (127.x.y.z, ::1, localhost).
bool IsLoopback(const std::string& host);

}  // namespace studio4d::view
