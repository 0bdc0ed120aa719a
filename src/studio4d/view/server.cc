// cpp-httplib wiring of the viewer's server; the path rules are in
// static_files.cc.
#include "studio4d/view/server.h"

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>
#include <system_error>

#include <httplib.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>

#include "studio4d/core/error.h"
#include "studio4d/view/static_files.h"

namespace studio4d::view {
namespace fs = std::filesystem;

namespace {

constexpr std::string_view kResultPrefix = "/result/";

bool HasViewerFiles(const fs::path& dir) {
  std::error_code error;
  return fs::is_regular_file(dir / "index.html", error) &&
         fs::is_regular_file(dir / "main.js", error);
}

// Reads the whole file now; false when it vanished or cannot be read (a run
// may replace a file between the path check and here).
bool ReadWhole(const fs::path& file, std::string* contents) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return false;
  *contents = std::move(buffer).str();
  return true;
}

const char* StatusText(int status) {
  switch (status) {
    case 400:
      return "bad request";
    case 403:
      return "forbidden: outside the served folders";
    case 404:
      return "not found";
    case 405:
      return "method not allowed";
    default:
      return "error";
  }
}

}  // namespace

void ViewServerOptions::Check() const {
  std::error_code error;
  if (!(live && result_dir.empty()) && !fs::is_directory(result_dir, error)) {
    ThrowInputError("result folder {} not found; pass the --out folder of a run",
                    result_dir.string());
  }
  if (!HasViewerFiles(viewer_dir)) {
    ThrowInputError(
        "viewer files (index.html, main.js) not found in {}; build them with "
        "`make build` (needs node and npm: scripts/install-deps.sh)",
        viewer_dir.string());
  }
  if (host.empty()) ThrowInputError("--host must not be empty");
  if (port < 0 || port > 65535)
    ThrowInputError("--port must be in [0, 65535], got {}", port);
}

struct ViewServer::Impl {
  httplib::Server server;
  fs::path result_root;
  fs::path viewer_root;
  std::string host;
  int port = 0;
  bool log_requests = false;
  std::shared_ptr<const LiveFeed> live;

  // The live endpoints; false when `path` is none of them.
  bool ServeLive(const httplib::Request& request, httplib::Response& response) const {
    const std::string& path = request.path;
    if (path == "/result/sequence.json") {
      response.set_header("Cache-Control", "no-store");
      response.set_content(live->sequence_json(), "application/json");
      return true;
    }
    if (path == "/live/state.json") {
      response.set_header("Cache-Control", "no-store");
      response.set_content(live->StateJson(), "application/json");
      return true;
    }
    if (path != "/live/next") return false;
    int64_t after = 0;
    if (request.has_param("after")) {
      try {
        after = std::stoll(request.get_param_value("after"));
      } catch (const std::exception&) {
        response.status = 400;
        return true;
      }
    }
    const std::optional<LiveFrame> frame =
        live->WaitNewer(after, std::chrono::milliseconds(2000));
    response.set_header("Cache-Control", "no-store");
    if (!frame) {
      response.status = live->finished() ? 410 : 204;
      return true;
    }
    response.set_header("X-Studio4d-Sequence", std::to_string(frame->sequence));
    response.set_header("X-Studio4d-Frame", std::to_string(frame->index));
    response.set_header("X-Studio4d-Time", std::to_string(frame->time_s));
    // The bytes are shared with the feed, which may drop them meanwhile.
    std::shared_ptr<const std::string> glb = frame->glb;
    response.set_content_provider(
        glb->size(), "model/gltf-binary",
        [glb](size_t offset, size_t length, httplib::DataSink& sink) {
          return sink.write(glb->data() + offset, length);
        });
    return true;
  }

  void Serve(const httplib::Request& request, httplib::Response& response) const {
    const std::string& path = request.path;
    if (live && ServeLive(request, response)) return;
    Resolved resolved;
    if (path.compare(0, kResultPrefix.size(), kResultPrefix) == 0) {
      if (result_root.empty()) {
        response.status = 404;
        return;
      }
      resolved =
          ResolveUnder(result_root, std::string_view(path).substr(kResultPrefix.size()),
                       /*directory_index=*/false);
    } else if (path == "/result") {
      resolved = {404, {}};
    } else {
      resolved = ResolveUnder(viewer_root, path, /*directory_index=*/true);
    }
    std::string body;
    if (resolved.status == 200 && !ReadWhole(resolved.file, &body)) resolved.status = 404;
    if (resolved.status != 200) {
      response.status = resolved.status;
      return;  // the error handler writes the body
    }
    // Nothing is cached: the result folder may be growing under a live run,
    // and a rebuilt viewer should show at the next reload.
    response.set_header("Cache-Control", "no-store");
    response.set_header("X-Content-Type-Options", "nosniff");
    response.set_content(std::move(body), ContentTypeFor(resolved.file));
  }
};

ViewServer::ViewServer(const ViewServerOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  if (!options.result_dir.empty()) impl_->result_root = fs::canonical(options.result_dir);
  impl_->live = options.live;
  impl_->viewer_root = fs::canonical(options.viewer_dir);
  impl_->host = options.host;
  impl_->log_requests = options.log_requests;
  Impl* impl = impl_.get();
  auto& server = impl_->server;
  server.Get(".*", [impl](const httplib::Request& request, httplib::Response& response) {
    impl->Serve(request, response);
  });
  server.set_error_handler([](const httplib::Request&, httplib::Response& response) {
    response.set_content(
        std::to_string(response.status) + " " + StatusText(response.status) + "\n",
        "text/plain; charset=utf-8");
  });
  // A handler that throws (say, a file system error we did not foresee)
  // answers 500 and the server goes on.
  server.set_exception_handler([](const httplib::Request& request,
                                  httplib::Response& response, std::exception_ptr) {
    spdlog::warn("view: internal error serving {}", request.path);
    response.status = 500;
    response.set_content("500 internal error\n", "text/plain; charset=utf-8");
  });
  server.set_logger(
      [impl](const httplib::Request& request, const httplib::Response& response) {
        if (impl->log_requests) {
          spdlog::info("{} {} -> {}", request.method, request.path, response.status);
        } else {
          spdlog::debug("{} {} -> {}", request.method, request.path, response.status);
        }
      });
  // cpp-httplib's default sets SO_REUSEPORT, with which a second server on a
  // taken port binds without error and the kernel splits the connections
  // between the two. SO_REUSEADDR alone still allows a quick restart.
  server.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  // The viewer reads a request's worth at a time; nothing legitimate posts.
  server.set_payload_max_length(1 << 16);
  if (options.port == 0) {
    impl_->port = server.bind_to_any_port(options.host);
  } else {
    impl_->port = server.bind_to_port(options.host, options.port) ? options.port : -1;
  }
  if (impl_->port <= 0) {
    ThrowInputError(
        "cannot listen on {}:{} (port taken, or no such address on this machine); pick "
        "another with --port or --host",
        options.host, options.port);
  }
}

ViewServer::~ViewServer() { Stop(); }

int ViewServer::port() const { return impl_->port; }

std::string ViewServer::url() const {
  const bool ipv6 = impl_->host.find(':') != std::string::npos;
  const std::string host = ipv6 ? "[" + impl_->host + "]" : impl_->host;
  return "http://" + host + ":" + std::to_string(impl_->port) + "/";
}

void ViewServer::Run() { impl_->server.listen_after_bind(); }

void ViewServer::Stop() { impl_->server.stop(); }

fs::path FindViewerDir() {
  if (const char* env = std::getenv("STUDIO4D_VIEWER_DIR"); env && *env) {
    if (!HasViewerFiles(env)) {
      ThrowInputError(
          "STUDIO4D_VIEWER_DIR={} holds no index.html and main.js; unset it or point it "
          "at "
          "the built viewer (build/share/studio4d/viewer after `make build`)",
          env);
    }
    return env;
  }
  std::vector<fs::path> candidates;
  std::error_code error;
  const fs::path exe = fs::read_symlink("/proc/self/exe", error);
  if (!error) {
    candidates.push_back(exe.parent_path().parent_path() / "share" / "studio4d" /
                         "viewer");
  }
  candidates.push_back(STUDIO4D_VIEWER_BUILD_DIR);
  std::string looked;
  for (const auto& dir : candidates) {
    if (HasViewerFiles(dir)) return dir;
    looked += (looked.empty() ? "" : ", ") + dir.string();
  }
  ThrowInputError(
      "the built viewer is missing (looked in {}); build it with `make build`, which "
      "runs "
      "npm ci and esbuild in viewer/ (needs node and npm: scripts/install-deps.sh)",
      looked);
}

bool IsLoopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

}  // namespace studio4d::view
