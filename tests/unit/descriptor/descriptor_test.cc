// The descriptor service's handlers on real meshes and bad input, and the service through
// an in-process server: the worker pool bounds concurrency and dead calls stop waiting.
#include <grpcpp/grpcpp.h>

#include <cmath>
#include <fstream>
#include <future>
#include <sstream>
#include <thread>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/lfd/layout.h"
#include "common/lfd/query_orientations.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "common/service/server.h"
#include "gtest/gtest.h"
#include "services/descriptor/handlers.h"
#include "services/descriptor/service.h"
#include "tests/util/test_data.h"

namespace lightbone::descriptor {
namespace {

v1::MeshFile MeshFileOf(const std::string& path, const std::string& filename) {
  EXPECT_TRUE(testing::Exists(path)) << testing::MissingDataHint(path);
  v1::MeshFile file;
  file.set_data(testing::ReadFileBytes(path));
  file.set_filename(filename);
  return file;
}

bool IsPng(const std::string& bytes) {
  return bytes.size() > 8 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
}

// A filled disc (or square) drawn black on white, PNG-encoded.
std::string DrawingPng(bool disc) {
  cv::Mat image(200, 200, CV_8UC1, cv::Scalar(255));
  if (disc) {
    cv::circle(image, {100, 100}, 60, cv::Scalar(0), cv::FILLED);
  } else {
    cv::rectangle(image, {40, 60}, {160, 140}, cv::Scalar(0), cv::FILLED);
  }
  std::vector<uchar> png;
  cv::imencode(".png", image, png);
  return std::string(png.begin(), png.end());
}

TEST(HandleExtractTest, RealMeshesGiveFullDescriptorsAndCounts) {
  for (const char* name : {"cube.off", "pig.off", "elephant.off"}) {
    v1::ExtractRequest request;
    *request.mutable_mesh() = MeshFileOf(testing::CgalMesh(name), name);
    request.set_want_thumbnail(true);
    v1::ExtractResponse response;
    const absl::Status status = HandleExtract(request, &response);
    ASSERT_TRUE(status.ok()) << name << ": " << status;
    EXPECT_EQ(response.lfd().data().size(), lfd::kDescriptorBytes);
    EXPECT_EQ(response.lfd().version(), lfd::kDescriptorVersion);
    // Counts agree with loading the same file directly.
    auto mesh = mesh::LoadMeshFile(testing::CgalMesh(name));
    ASSERT_TRUE(mesh.ok()) << mesh.status();
    EXPECT_EQ(response.vertex_count(), mesh->VertexCount());
    EXPECT_EQ(response.face_count(), mesh->FaceCount());
    EXPECT_TRUE(IsPng(response.thumbnail_png())) << name;
    EXPECT_GT(response.extract_ms(), 0);
  }
}

TEST(HandleExtractTest, SameBytesSameDescriptorWithoutThumbnail) {
  v1::ExtractRequest request;
  *request.mutable_mesh() = MeshFileOf(testing::CgalMesh("pig.off"), "pig.off");
  v1::ExtractResponse a, b;
  ASSERT_TRUE(HandleExtract(request, &a).ok());
  ASSERT_TRUE(HandleExtract(request, &b).ok());
  EXPECT_EQ(a.lfd().data(), b.lfd().data());
  EXPECT_TRUE(a.thumbnail_png().empty());
}

TEST(HandleExtractTest, QueryOrientationsAddExtraDescriptors) {
  v1::ExtractRequest request;
  *request.mutable_mesh() = MeshFileOf(testing::CgalMesh("pig.off"), "pig.off");
  v1::ExtractResponse plain;
  ASSERT_TRUE(HandleExtract(request, &plain).ok());
  EXPECT_EQ(plain.extra_lfd_size(), 0);
  request.set_query_orientations(1);
  v1::ExtractResponse one;
  ASSERT_TRUE(HandleExtract(request, &one).ok());
  EXPECT_EQ(one.extra_lfd_size(), 0);
  request.set_query_orientations(4);
  v1::ExtractResponse four;
  ASSERT_TRUE(HandleExtract(request, &four).ok());
  // The stored descriptor is unchanged; 3 more, all full and distinct from it.
  EXPECT_EQ(four.lfd().data(), plain.lfd().data());
  ASSERT_EQ(four.extra_lfd_size(), 3);
  for (const v1::LightFieldDescriptor& extra : four.extra_lfd()) {
    EXPECT_EQ(extra.data().size(), lfd::kDescriptorBytes);
    EXPECT_EQ(extra.version(), lfd::kDescriptorVersion);
    EXPECT_NE(extra.data(), plain.lfd().data());
  }
  request.set_query_orientations(lfd::kMaxQueryOrientations + 1);
  v1::ExtractResponse too_many;
  const absl::Status status = HandleExtract(request, &too_many);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
  EXPECT_NE(std::string(status.message()).find("query_orientations"), std::string::npos) << status;

  // query_erosion: one more descriptor after the turned ones, the eroded first orientation.
  request.set_query_orientations(2);
  request.set_query_erosion(2);
  v1::ExtractResponse eroded;
  ASSERT_TRUE(HandleExtract(request, &eroded).ok());
  EXPECT_EQ(eroded.lfd().data(), plain.lfd().data());
  ASSERT_EQ(eroded.extra_lfd_size(), 2);
  EXPECT_EQ(eroded.extra_lfd(0).data(), four.extra_lfd(0).data());
  EXPECT_EQ(eroded.extra_lfd(1).data().size(), lfd::kDescriptorBytes);
  EXPECT_NE(eroded.extra_lfd(1).data(), plain.lfd().data());
  EXPECT_TRUE(eroded.eroded());
  EXPECT_EQ(eroded.fold_degrees(), 0);  // not gated: not measured
  // Only for rough queries when asked: the pig's smooth surface folds by a few degrees
  // over a quarter of its edge length, the same pig with vertex noise by tens.
  request.set_query_erosion_min_fold_degrees(15);
  v1::ExtractResponse smooth;
  ASSERT_TRUE(HandleExtract(request, &smooth).ok());
  EXPECT_FALSE(smooth.eroded());
  EXPECT_GT(smooth.fold_degrees(), 1);
  EXPECT_LT(smooth.fold_degrees(), 15);
  ASSERT_EQ(smooth.extra_lfd_size(), 1);
  EXPECT_EQ(smooth.extra_lfd(0).data(), four.extra_lfd(0).data());
  {
    auto pig = mesh::LoadMeshFile(testing::CgalMesh("pig.off"));
    ASSERT_TRUE(pig.ok()) << pig.status();
    auto noisy = mesh::JitterVertices(*pig, 3);
    ASSERT_TRUE(noisy.ok()) << noisy.status();
    v1::ExtractRequest rough = request;
    rough.mutable_mesh()->set_data(mesh::ToOffString(*noisy));
    rough.mutable_mesh()->set_filename("noisy.off");
    v1::ExtractResponse answer;
    ASSERT_TRUE(HandleExtract(rough, &answer).ok());
    EXPECT_TRUE(answer.eroded());
    EXPECT_GT(answer.fold_degrees(), 15);
    EXPECT_EQ(answer.extra_lfd_size(), 2);
  }
  {
    // A query mesh is measured for roughness only once it is valid.
    v1::ExtractRequest broken = request;
    broken.mutable_mesh()->set_data("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9999\n");
    broken.mutable_mesh()->set_filename("bad-index.off");
    v1::ExtractResponse answer;
    const absl::Status st = HandleExtract(broken, &answer);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
  }
  for (float bad : {-1.0f, 181.0f, std::nanf("")}) {
    request.set_query_erosion_min_fold_degrees(bad);
    v1::ExtractResponse refused;
    const absl::Status st = HandleExtract(request, &refused);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(std::string(st.message()).find("query_erosion_min_fold_degrees"), std::string::npos) << st;
  }
  request.set_query_erosion_min_fold_degrees(0);
  request.set_query_erosion(lfd::kMaxQueryErosion + 1);
  v1::ExtractResponse too_wide;
  const absl::Status wide = HandleExtract(request, &too_wide);
  EXPECT_EQ(wide.code(), absl::StatusCode::kInvalidArgument) << wide;
  EXPECT_NE(std::string(wide.message()).find("query_erosion"), std::string::npos) << wide;
}

TEST(HandleExtractTest, FurnitureObj) {
  const std::string path = testing::FurnitureRoot() + "/Scopia/scopia/chair/chair.obj";
  v1::ExtractRequest request;
  *request.mutable_mesh() = MeshFileOf(path, "chair.obj");
  v1::ExtractResponse response;
  const absl::Status status = HandleExtract(request, &response);
  ASSERT_TRUE(status.ok()) << status;
  EXPECT_EQ(response.lfd().data().size(), lfd::kDescriptorBytes);
  EXPECT_GT(response.face_count(), 0u);
}

TEST(HandleExtractTest, BadInputIsInvalidArgumentWithAMessage) {
  struct Case {
    const char* what;
    std::string data;
    std::string filename;
    uint32_t thumbnail_size;
    const char* mentions;
  };
  const std::vector<Case> cases = {
      {"empty data", "", "x.off", 0, "no data"},
      {"garbage", "\x01\x02 not a mesh \xff\xfe", "garbage.off", 0, "garbage.off"},
      {"garbage ply", "ply\nformat ascii 1.0\nelement vertex 99\nend_header\n1 2", "bad.ply", 0,
       "bad.ply"},
      {"filename too long", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
       std::string(kMaxFilenameChars + 1, 'a'), 0, "1024"},
      {"thumbnail too large", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "t.off", 2000,
       "thumbnail size"},
  };
  for (const Case& c : cases) {
    v1::ExtractRequest request;
    request.mutable_mesh()->set_data(c.data);
    request.mutable_mesh()->set_filename(c.filename);
    request.set_want_thumbnail(c.thumbnail_size != 0);
    request.set_thumbnail_size(c.thumbnail_size);
    v1::ExtractResponse response;
    const absl::Status status = HandleExtract(request, &response);
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << c.what << ": " << status;
    EXPECT_NE(std::string(status.message()).find(c.mentions), std::string::npos)
        << c.what << ": " << status;
  }
}

TEST(HandleThumbnailTest, SizesAndLimits) {
  v1::ThumbnailRequest request;
  *request.mutable_mesh() = MeshFileOf(testing::CgalMesh("cube.off"), "cube.off");
  v1::ThumbnailResponse response;
  ASSERT_TRUE(HandleThumbnail(request, &response).ok());
  ASSERT_TRUE(IsPng(response.png()));
  // PNG IHDR: width and height as big-endian 32-bit at bytes 16 and 20; default 128.
  auto be32 = [&](size_t at) {
    const auto* p = reinterpret_cast<const unsigned char*>(response.png().data()) + at;
    return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
  };
  EXPECT_EQ(be32(16), kDefaultThumbnailSize);
  EXPECT_EQ(be32(20), kDefaultThumbnailSize);
  request.set_size(64);
  ASSERT_TRUE(HandleThumbnail(request, &response).ok());
  EXPECT_EQ(be32(16), 64u);
  request.set_size(kMaxThumbnailSize + 1);
  EXPECT_EQ(HandleThumbnail(request, &response).code(), absl::StatusCode::kInvalidArgument);
}

TEST(HandleExtractSketchTest, OneRecordPerImageAndLimits) {
  v1::ExtractSketchRequest request;
  request.add_images(DrawingPng(true));
  request.add_images(DrawingPng(false));
  v1::ExtractSketchResponse response;
  const absl::Status status = HandleExtractSketch(request, &response);
  ASSERT_TRUE(status.ok()) << status;
  EXPECT_EQ(response.sketch().image_count(), 2u);
  EXPECT_EQ(response.sketch().data().size(), 2u * lfd::kImageStride);
  EXPECT_EQ(response.sketch().version(), lfd::kDescriptorVersion);
  // A disc and a rectangle have different features.
  EXPECT_NE(response.sketch().data().substr(0, lfd::kImageStride),
            response.sketch().data().substr(lfd::kImageStride));

  v1::ExtractSketchRequest none;
  EXPECT_EQ(HandleExtractSketch(none, &response).code(), absl::StatusCode::kInvalidArgument);
  v1::ExtractSketchRequest many;
  for (int i = 0; i <= kMaxSketchImages; ++i) many.add_images(DrawingPng(true));
  const absl::Status too_many = HandleExtractSketch(many, &response);
  EXPECT_EQ(too_many.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(too_many.message()).find("17"), std::string::npos) << too_many;
  v1::ExtractSketchRequest big;
  big.add_images(std::string(kMaxSketchImageBytes + 1, '\0'));
  EXPECT_EQ(HandleExtractSketch(big, &response).code(), absl::StatusCode::kInvalidArgument);
  v1::ExtractSketchRequest garbage;
  garbage.add_images("definitely not an image");
  EXPECT_EQ(HandleExtractSketch(garbage, &response).code(), absl::StatusCode::kInvalidArgument);
  v1::ExtractSketchRequest empty;
  empty.add_images("");
  EXPECT_EQ(HandleExtractSketch(empty, &response).code(), absl::StatusCode::kInvalidArgument);
}

class DescriptorServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    service_ = std::make_unique<DescriptorServiceImpl>(1);
    service::ServerOptions options;
    options.name = "descriptor-test";
    auto started = service::StartServer(options, {service_.get()});
    ASSERT_TRUE(started.ok()) << started.status();
    server_ = std::move(started->server);
    grpc::ChannelArguments args;
    stub_ = v1::DescriptorService::NewStub(server_->InProcessChannel(args));
  }
  void TearDown() override { server_->Shutdown(std::chrono::system_clock::now()); }

  std::unique_ptr<DescriptorServiceImpl> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::DescriptorService::Stub> stub_;
};

TEST_F(DescriptorServerTest, ConcurrentCallsOnOneWorkerAllSucceed) {
  EXPECT_EQ(service_->workers(), 1);
  v1::ExtractRequest request;
  *request.mutable_mesh() = MeshFileOf(testing::CgalMesh("elephant.off"), "elephant.off");
  std::vector<std::future<std::pair<grpc::Status, std::string>>> calls;
  for (int i = 0; i < 4; ++i) {
    calls.push_back(std::async(std::launch::async, [&] {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
      v1::ExtractResponse response;
      grpc::Status status = stub_->Extract(&ctx, request, &response);
      return std::make_pair(status, response.lfd().data());
    }));
  }
  std::string first;
  for (auto& call : calls) {
    auto [status, data] = call.get();
    ASSERT_TRUE(status.ok()) << status.error_message();
    if (first.empty()) first = data;
    EXPECT_EQ(data, first) << "one worker thread, same input: same descriptor";
  }
}

TEST_F(DescriptorServerTest, ErrorsCrossTheWireWithTheirCode) {
  v1::ExtractRequest request;
  request.mutable_mesh()->set_filename("nothing.obj");
  grpc::ClientContext ctx;
  v1::ExtractResponse response;
  const grpc::Status status = stub_->Extract(&ctx, request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("nothing.obj"), std::string::npos);
}

TEST_F(DescriptorServerTest, CallThatDiesInTheQueueIsSkipped) {
  // Four extractions of the largest CGAL sample queue up on the single worker (each far
  // longer than the deadline below, on any machine this runs on); a fifth call with a
  // short deadline waits behind them, gets DEADLINE_EXCEEDED, and its job is dropped
  // unstarted.
  v1::ExtractRequest request;
  *request.mutable_mesh() = MeshFileOf(testing::CgalMesh("armadillo.off"), "armadillo.off");
  request.set_want_thumbnail(true);
  request.set_thumbnail_size(1024);
  std::vector<std::future<grpc::Status>> busy;
  for (int i = 0; i < 4; ++i) {
    busy.push_back(std::async(std::launch::async, [&] {
      grpc::ClientContext ctx;
      v1::ExtractResponse response;
      return stub_->Extract(&ctx, request, &response);
    }));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(100));
    v1::ExtractResponse response;
    const grpc::Status status = stub_->Extract(&ctx, request, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << status.error_message();
  }
  for (auto& call : busy) EXPECT_TRUE(call.get().ok());
  // The pool is FIFO: once a later call has finished, the dead job has been dropped.
  {
    grpc::ClientContext ctx;
    v1::ExtractResponse response;
    request.set_want_thumbnail(false);
    ASSERT_TRUE(stub_->Extract(&ctx, request, &response).ok());
  }
  EXPECT_EQ(service_->skipped_jobs(), 1);
}

}  // namespace
}  // namespace lightbone::descriptor
