// Tests of the viewer's HTTP server over real sockets: what it serves, with
// which content types, what it refuses (traversal in plain, percent-encoded
// and symlink forms; malformed requests), and that it keeps serving after.
#include "studio4d/view/server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "studio4d/core/test_util.h"

namespace studio4d::view {
namespace {
namespace fs = std::filesystem;

void Write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << text;
}

// True once `answer` holds the headers and as many body bytes as
// Content-Length says.
bool Complete(const std::string& answer) {
  const size_t end = answer.find("\r\n\r\n");
  if (end == std::string::npos) return false;
  const size_t field = answer.find("Content-Length: ");
  if (field == std::string::npos || field > end) return true;
  const size_t length = std::stoul(answer.substr(field + 16));
  return answer.size() >= end + 4 + length;
}

// Sends `bytes` as they are (no client library that would clean the path up)
// and returns everything the server answers before closing.
std::string Exchange(int port, const std::string& bytes) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return {};
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string answer;
  if (connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0) {
    ssize_t sent = 0;
    while (sent < static_cast<ssize_t>(bytes.size())) {
      const ssize_t n = send(fd, bytes.data() + sent, bytes.size() - sent, 0);
      if (n <= 0) break;
      sent += n;
    }
    // A malformed request may leave the server waiting for the rest: give up
    // after a second rather than hang.
    timeval timeout{1, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
    char buffer[4096];
    for (ssize_t n; (n = recv(fd, buffer, sizeof(buffer), 0)) > 0;) {
      answer.append(buffer, n);
      if (Complete(answer)) break;  // the server may keep the connection open
    }
  }
  close(fd);
  return answer;
}

struct Reply {
  int status = 0;
  std::string head;  // status line and headers
  std::string body;
};

Reply Get(int port, const std::string& target) {
  const std::string raw =
      Exchange(port, "GET " + target +
                         " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  Reply reply;
  if (raw.size() > 12 && raw.compare(0, 5, "HTTP/") == 0)
    reply.status = std::stoi(raw.substr(9, 3));
  const size_t split = raw.find("\r\n\r\n");
  reply.head = raw.substr(0, split);
  if (split != std::string::npos) reply.body = raw.substr(split + 4);
  return reply;
}

class ServerTest : public ::testing::Test {
 protected:
  ServerTest() {
    base_ = fs::canonical(tmp_.path());
    Write(base_ / "viewer" / "index.html", "<html>viewer</html>");
    Write(base_ / "viewer" / "main.js", "console.log(1);");
    Write(base_ / "viewer" / "style.css", "body{}");
    Write(base_ / "result" / "sequence.json", R"({"frames": []})");
    Write(base_ / "result" / "meshes" / "000000.glb", std::string("glTF\x02\0\0\0", 8));
    Write(base_ / "result" / "report.html", "<html>report</html>");
    Write(base_ / "result" / "masks" / "cam00" / "000000.png", "\x89PNG");
    Write(base_ / "result" / "photo.jpg", "\xff\xd8");
    Write(base_ / "secret.txt", "SECRET");
    fs::create_directory_symlink(base_, base_ / "result" / "up");
    fs::create_symlink(base_ / "secret.txt", base_ / "result" / "leak.txt");

    ViewServerOptions options;
    options.result_dir = base_ / "result";
    options.viewer_dir = base_ / "viewer";
    options.port = 0;
    server_ = std::make_unique<ViewServer>(options);
    port_ = server_->port();
    thread_ = std::thread([this] { server_->Run(); });
    // Stop() only takes effect once the server is listening: wait for it.
    for (int i = 0; i < 200 && Get(port_, "/").status != 200; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  ~ServerTest() override {
    server_->Stop();
    thread_.join();
  }

  void ExpectRefused(const std::string& target) {
    const Reply reply = Get(port_, target);
    EXPECT_TRUE(reply.status == 403 || reply.status == 404)
        << target << " -> " << reply.status;
    EXPECT_EQ(reply.body.find("SECRET"), std::string::npos) << target;
    EXPECT_EQ(Get(port_, "/").status, 200) << "server stopped serving after " << target;
  }

  core::TempDir tmp_;
  fs::path base_;
  std::unique_ptr<ViewServer> server_;
  int port_ = 0;
  std::thread thread_;
};

TEST_F(ServerTest, ServesViewerAndResultWithContentTypes) {
  EXPECT_EQ(server_->url(), "http://127.0.0.1:" + std::to_string(port_) + "/");
  struct Case {
    const char* target;
    const char* type;
  };
  for (const Case& c :
       {Case{"/", "text/html"}, Case{"/index.html", "text/html"},
        Case{"/main.js", "text/javascript"}, Case{"/style.css", "text/css"},
        Case{"/result/sequence.json", "application/json"},
        Case{"/result/meshes/000000.glb", "model/gltf-binary"},
        Case{"/result/report.html", "text/html"},
        Case{"/result/masks/cam00/000000.png", "image/png"},
        Case{"/result/photo.jpg", "image/jpeg"}}) {
    const Reply reply = Get(port_, c.target);
    EXPECT_EQ(reply.status, 200) << c.target;
    EXPECT_NE(reply.head.find(std::string("Content-Type: ") + c.type), std::string::npos)
        << c.target << "\n"
        << reply.head;
  }
  EXPECT_EQ(Get(port_, "/").body, "<html>viewer</html>");
  EXPECT_EQ(Get(port_, "/result/meshes/000000.glb").body.size(), 8u);
}

TEST_F(ServerTest, ReadsAGrowingFolderOnEveryRequest) {
  const Reply first = Get(port_, "/result/sequence.json");
  EXPECT_NE(first.head.find("Cache-Control: no-store"), std::string::npos);
  EXPECT_EQ(Get(port_, "/result/meshes/000001.glb").status, 404);
  Write(base_ / "result" / "sequence.json", R"({"frames": [0, 1]})");
  Write(base_ / "result" / "meshes" / "000001.glb", "glTF");
  EXPECT_EQ(Get(port_, "/result/sequence.json").body, R"({"frames": [0, 1]})");
  EXPECT_EQ(Get(port_, "/result/meshes/000001.glb").status, 200);
}

TEST_F(ServerTest, MissingFrameIsNotFound) {
  const Reply reply = Get(port_, "/result/meshes/000042.glb");
  EXPECT_EQ(reply.status, 404);
  EXPECT_NE(reply.body.find("not found"), std::string::npos);
  EXPECT_EQ(Get(port_, "/result/meshes/").status, 404);  // no listings
  EXPECT_EQ(Get(port_, "/result").status, 404);
}

TEST_F(ServerTest, TraversalIsRefused) {
  for (const char* target :
       {"/result/../secret.txt", "/../secret.txt", "/result/meshes/../../secret.txt",
        "/result/%2e%2e%2fsecret.txt", "/result/%2E%2E/secret.txt",
        "/%2e%2e%2f%2e%2e%2fsecret.txt", "/result/..%2fsecret.txt",
        "/result/%2e%2e%5csecret.txt", "/result/up/secret.txt", "/result/leak.txt",
        "/result/sequence.json%00.html", "/result/../../../../etc/passwd"}) {
    ExpectRefused(target);
  }
  EXPECT_EQ(Get(port_, "/result/up/secret.txt").status, 403);
  EXPECT_EQ(Get(port_, "/result/%2e%2e%2fsecret.txt").status, 403);
}

TEST_F(ServerTest, MalformedRequestsGetBadRequestAndServingGoesOn) {
  const std::vector<std::string> requests = {
      "GARBAGE\r\n\r\n", "GET\r\n\r\n",
      "GET / HTTP/1.1\r\nHost: x",  // cut off in the headers
      std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03", 11),  // a TLS hello
      "GET /%zz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"};
  for (const std::string& raw : requests) {
    const std::string answer = Exchange(port_, raw);
    // Either a 400 or a closed connection; never a file.
    EXPECT_TRUE(answer.empty() || answer.compare(0, 12, "HTTP/1.1 400") == 0 ||
                answer.compare(0, 12, "HTTP/1.1 404") == 0)
        << raw << " -> " << answer.substr(0, 40);
    EXPECT_EQ(Get(port_, "/").status, 200) << "server stopped serving after " << raw;
  }
  EXPECT_EQ(Exchange(port_, "GARBAGE\r\n\r\n").compare(0, 12, "HTTP/1.1 400"), 0);
  // A client that connects and leaves at once does not hurt either.
  Exchange(port_, "");
  EXPECT_EQ(Get(port_, "/result/sequence.json").status, 200);
}

TEST_F(ServerTest, ATakenPortIsAnErrorNotAShare) {
  ViewServerOptions options;
  options.result_dir = base_ / "result";
  options.viewer_dir = base_ / "viewer";
  options.port = port_;
  core::ExpectInputError([&] { ViewServer second(options); }, "cannot listen");
  EXPECT_EQ(Get(port_, "/").status, 200);
}

TEST(ServerOptions, LoopbackByDefaultAndChecked) {
  EXPECT_TRUE(IsLoopback(ViewServerOptions().host));
  EXPECT_FALSE(IsLoopback("0.0.0.0"));
  core::TempDir tmp;
  ViewServerOptions options;
  options.result_dir = tmp.path() / "none";
  options.viewer_dir = tmp.path();
  core::ExpectInputError([&] { options.Check(); }, "result folder");
  options.result_dir = tmp.path();
  core::ExpectInputError([&] { options.Check(); }, "make build");
}

// A live feed: sequence.json and the newest model come from memory, the
// long poll answers at once when a newer model is there, 410 at the end.
TEST(LiveServerTest, ServesTheFeedsNewestModelAndItsEnd) {
  core::TempDir tmp;
  const fs::path viewer = fs::canonical(tmp.path()) / "viewer";
  Write(viewer / "index.html", "<html>viewer</html>");
  Write(viewer / "main.js", "console.log(1);");
  auto feed = std::make_shared<LiveFeed>(R"({"live": true})");
  ViewServerOptions options;
  options.live = feed;
  options.viewer_dir = viewer;
  options.port = 0;
  ViewServer server(options);
  std::thread thread([&server] { server.Run(); });
  const int port = server.port();
  for (int i = 0; i < 200 && Get(port, "/").status != 200; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const Reply sequence = Get(port, "/result/sequence.json");
  EXPECT_EQ(sequence.status, 200);
  EXPECT_EQ(sequence.body, R"({"live": true})");
  EXPECT_EQ(Get(port, "/result/meshes/000000.glb").status, 404);  // no result folder

  feed->Publish(7, 0.28, "model seven");
  feed->Publish(8, 0.32, "model eight");
  const Reply newest = Get(port, "/live/next?after=0");
  EXPECT_EQ(newest.status, 200);
  EXPECT_EQ(newest.body, "model eight");
  EXPECT_NE(newest.head.find("model/gltf-binary"), std::string::npos) << newest.head;
  EXPECT_NE(newest.head.find("X-Studio4d-Sequence: 2"), std::string::npos) << newest.head;
  EXPECT_NE(newest.head.find("X-Studio4d-Frame: 8"), std::string::npos) << newest.head;
  EXPECT_EQ(Get(port, "/live/next?after=x").status, 400);
  const Reply state = Get(port, "/live/state.json");
  EXPECT_NE(state.body.find("\"published\":2"), std::string::npos) << state.body;

  // A poll that waits is answered by the next model.
  std::thread publisher([&feed] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    feed->Publish(9, 0.36, "model nine");
  });
  const Reply waited = Get(port, "/live/next?after=2");
  publisher.join();
  EXPECT_EQ(waited.status, 200);
  EXPECT_EQ(waited.body, "model nine");
  feed->Finish();
  EXPECT_EQ(Get(port, "/live/next?after=3").status, 410);
  server.Stop();
  thread.join();
}

}  // namespace
}  // namespace studio4d::view
