// The HTTP server of `studio4d view`: the web viewer's files at "/" and one
// result folder at "/result/", nothing else.
//
// Files are read from disk on every request and sent with "no-store", so a
// folder that a run is still writing (sequence.json growing, new GLBs) is
// seen as it is now. Requests that try to leave either folder get 403, missing
// files 404, malformed requests 400 (cpp-httplib); none of them stops the
// server. It listens on loopback unless told otherwise.
//
// Live (ViewServerOptions::live): result/sequence.json is the feed's, and
//   GET /live/next?after=S  the newest model published after sequence S, as
//                           model/gltf-binary with headers X-Studio4d-Sequence,
//                           X-Studio4d-Frame, X-Studio4d-Time; after a wait
//                           of up to 2 s without one, 204 (ask again), or 410
//                           once the stream has ended
//   GET /live/state.json    LiveFeed::StateJson()
// Other result/ files come from result_dir when one is given.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "studio4d/view/live_feed.h"

namespace studio4d::view {

struct ViewServerOptions {
  // The result folder to serve (sequence.json, meshes/, report.html, ...);
  // may be empty when `live` is set.
  std::filesystem::path result_dir;
  // A live feed to serve (see above); null for a result folder's files only.
  std::shared_ptr<const LiveFeed> live;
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
