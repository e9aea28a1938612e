// The reconstruction service: handlers without a server, and the gRPC service in-process.
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>

#include "common/mesh/mesh_io.h"
#include "common/meshopt/progressive.h"
#include "common/meshopt/topology.h"
#include "common/service/server.h"
#include "gtest/gtest.h"
#include "services/reconstruct/handlers.h"
#include "services/reconstruct/service.h"
#include "tests/unit/meshopt/test_meshes.h"

namespace lightbone::reconstruct_service {
namespace {

v1::MeshFile MeshFileOf(const std::string& name) {
  v1::MeshFile f;
  std::ifstream in(testing::CgalMesh(name), std::ios::binary);
  f.set_data(std::string(std::istreambuf_iterator<char>(in), {}));
  f.set_filename(name);
  EXPECT_FALSE(f.data().empty()) << testing::MissingDataHint(testing::CgalMesh(name));
  return f;
}

mesh::TriangleMesh Parse(const v1::MeshFile& f) {
  auto m = mesh::LoadMeshFromMemory(f.data(), f.filename());
  EXPECT_TRUE(m.ok()) << m.status();
  return m.ok() ? *m : mesh::TriangleMesh{};
}

TEST(ReconstructHandlers, SimplifyReturnsAClosedMeshAtTheTarget) {
  v1::SimplifyRequest req;
  *req.mutable_mesh() = MeshFileOf("armadillo.off");
  req.set_target_faces(4000);
  v1::SimplifyResponse resp;
  ASSERT_TRUE(HandleSimplify(req, &resp).ok());
  EXPECT_EQ(resp.input_faces(), 52000u);
  EXPECT_LE(resp.output_faces(), 4000u);
  EXPECT_TRUE(resp.reached_target());
  EXPECT_TRUE(resp.topology().closed());
  EXPECT_EQ(resp.mesh().filename(), "simplified.ply");
  const mesh::TriangleMesh out = Parse(resp.mesh());
  EXPECT_EQ(out.faces.size(), resp.output_faces());
  EXPECT_TRUE(meshopt::AnalyzeTopology(out).IsClosedManifold());
  // OFF output and remeshing.
  req.set_output_format("off");
  req.set_remesh_edge_length(0.03);
  ASSERT_TRUE(HandleSimplify(req, &resp).ok());
  EXPECT_EQ(resp.mesh().filename(), "simplified.off");
  EXPECT_TRUE(resp.topology().manifold());
}

TEST(ReconstructHandlers, BadRequestsAreInvalidArgument) {
  v1::SimplifyResponse resp;
  v1::SimplifyRequest empty;
  empty.set_target_faces(10);
  EXPECT_EQ(HandleSimplify(empty, &resp).code(), absl::StatusCode::kInvalidArgument);
  v1::SimplifyRequest no_target;
  *no_target.mutable_mesh() = MeshFileOf("eight.off");
  EXPECT_EQ(HandleSimplify(no_target, &resp).code(), absl::StatusCode::kInvalidArgument);
  v1::SimplifyRequest format = no_target;
  format.set_target_faces(10);
  format.set_output_format("obj");
  EXPECT_EQ(HandleSimplify(format, &resp).code(), absl::StatusCode::kInvalidArgument);
  v1::SimplifyRequest garbage;
  garbage.mutable_mesh()->set_data("OFF\n3 1 0\n0 0 0\n");
  garbage.mutable_mesh()->set_filename("x.off");
  garbage.set_target_faces(1);
  EXPECT_EQ(HandleSimplify(garbage, &resp).code(), absl::StatusCode::kInvalidArgument);
  v1::BuildProgressiveRequest chunk;
  *chunk.mutable_mesh() = MeshFileOf("eight.off");
  chunk.set_max_chunk_vsplits(5);
  v1::BuildProgressiveResponse presp;
  EXPECT_EQ(HandleBuildProgressive(chunk, &presp).code(), absl::StatusCode::kInvalidArgument);
  v1::StreamProgressiveRequest neither;
  EXPECT_EQ(HandleStreamProgressive(neither, [](const auto&) { return true; }).code(),
            absl::StatusCode::kInvalidArgument);
  v1::StreamProgressiveRequest corrupt;
  corrupt.set_lbpm("LBPM\x01\x00garbage");
  EXPECT_EQ(HandleStreamProgressive(corrupt, [](const auto&) { return true; }).code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ReconstructHandlers, ProgressStopsLongWork) {
  v1::SimplifyRequest req;
  *req.mutable_mesh() = MeshFileOf("armadillo.off");
  req.set_target_faces(10);
  v1::SimplifyResponse resp;
  EXPECT_EQ(HandleSimplify(req, &resp, [](double, std::string_view) { return false; }).code(),
            absl::StatusCode::kCancelled);
}

TEST(ReconstructHandlers, ReconstructValidatesScans) {
  v1::ReconstructResponse resp;
  EXPECT_EQ(HandleReconstruct({}, &resp).code(), absl::StatusCode::kInvalidArgument);
  v1::ReconstructRequest only_options;
  EXPECT_EQ(HandleReconstruct({only_options}, &resp).code(), absl::StatusCode::kInvalidArgument);
  v1::ReconstructRequest req;
  v1::ScanInput* s = req.add_scans();
  s->set_name("front");
  s->set_depth_png("not a png");
  const absl::Status no_intrinsics = HandleReconstruct({req}, &resp);
  if (HaveReconstruction()) {
    EXPECT_EQ(no_intrinsics.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(no_intrinsics.message().find("front"), std::string::npos) << no_intrinsics;
    s->mutable_intrinsics()->set_fx(300);
    s->mutable_intrinsics()->set_fy(300);
    s->mutable_intrinsics()->set_width(4);
    s->mutable_intrinsics()->set_height(4);
    EXPECT_EQ(HandleReconstruct({req}, &resp).code(), absl::StatusCode::kInvalidArgument);
    v1::ReconstructRequest pose;
    pose.add_scans()->set_point_cloud_ply("ply\nformat ascii 1.0\nelement vertex 0\nend_header\n");
    EXPECT_EQ(HandleReconstruct({pose}, &resp).code(), absl::StatusCode::kInvalidArgument);
  } else {
    EXPECT_EQ(no_intrinsics.code(), absl::StatusCode::kUnimplemented);
  }
}

class ReconstructServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    service::ServerOptions options;
    options.name = "reconstruct-test";
    auto started = service::StartServer(options, {&service_});
    ASSERT_TRUE(started.ok()) << started.status();
    server_ = std::move(started->server);
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(256 << 20);
    stub_ = v1::ReconstructService::NewStub(server_->InProcessChannel(args));
  }
  void TearDown() override { server_->Shutdown(std::chrono::system_clock::now()); }

  static void Deadline(grpc::ClientContext* ctx, int ms) {
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(ms));
  }

  ReconstructServiceImpl service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::ReconstructService::Stub> stub_;
};

// BuildProgressive and StreamProgressive agree: the streamed pieces concatenate to the
// built stream, arrive coarse first with growing sizes, and decode to the input exactly.
TEST_F(ReconstructServerTest, StreamProgressiveSendsBaseThenRefinements) {
  const v1::MeshFile file = MeshFileOf("armadillo.off");
  const mesh::TriangleMesh input = Parse(file);
  v1::BuildProgressiveRequest build;
  *build.mutable_mesh() = file;
  v1::BuildProgressiveResponse built;
  {
    grpc::ClientContext ctx;
    Deadline(&ctx, 60000);
    ASSERT_TRUE(stub_->BuildProgressive(&ctx, build, &built).ok());
  }
  EXPECT_EQ(built.stats().vertices(), input.vertices.size());
  EXPECT_NEAR(built.stats().bytes_per_vertex(), double(built.lbpm().size()) / input.vertices.size(), 1e-9);
  for (bool from_mesh : {true, false}) {
    v1::StreamProgressiveRequest req;
    if (from_mesh) {
      *req.mutable_mesh() = file;
    } else {
      req.set_lbpm(built.lbpm());
    }
    grpc::ClientContext ctx;
    Deadline(&ctx, 60000);
    auto reader = stub_->StreamProgressive(&ctx, req);
    v1::StreamProgressiveResponse msg;
    std::string joined;
    size_t progress = 0, pieces = 0;
    uint64_t last_vertices = 0;
    meshopt::ProgressiveDecoder decoder;
    while (reader->Read(&msg)) {
      if (msg.has_progress()) {
        EXPECT_EQ(pieces, 0u) << "progress comes before the data";
        ++progress;
        continue;
      }
      if (pieces == 0) {
        EXPECT_TRUE(msg.has_stats());
        EXPECT_EQ(msg.vertices(), msg.stats().base_vertices());
      }
      EXPECT_GT(msg.vertices(), last_vertices);
      last_vertices = msg.vertices();
      ASSERT_TRUE(decoder.Feed(msg.data()).ok());
      EXPECT_EQ(decoder.VertexCount(), msg.vertices());
      joined += msg.data();
      ++pieces;
    }
    ASSERT_TRUE(reader->Finish().ok());
    EXPECT_EQ(joined, built.lbpm());
    EXPECT_GT(pieces, 3u);
    if (from_mesh) EXPECT_GT(progress, 0u);
    EXPECT_TRUE(meshopt::SameMeshUpToOrder(input, decoder.Mesh()));
  }
}

TEST_F(ReconstructServerTest, SimplifyOverTheWireAndDeadlines) {
  v1::SimplifyRequest req;
  *req.mutable_mesh() = MeshFileOf("bull.off");
  req.set_target_faces(1000);
  v1::SimplifyResponse resp;
  {
    grpc::ClientContext ctx;
    Deadline(&ctx, 60000);
    const grpc::Status s = stub_->Simplify(&ctx, req, &resp);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_LE(resp.output_faces(), 1000u);
  }
  {
    grpc::ClientContext ctx;
    Deadline(&ctx, 60000);
    v1::SimplifyRequest bad = req;
    bad.set_max_error(2);
    EXPECT_EQ(stub_->Simplify(&ctx, bad, &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  {
    grpc::ClientContext ctx;
    Deadline(&ctx, 1);
    EXPECT_EQ(stub_->Simplify(&ctx, req, &resp).error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  }
}

TEST_F(ReconstructServerTest, ReconstructWithoutScans) {
  grpc::ClientContext ctx;
  Deadline(&ctx, 10000);
  v1::ReconstructResponse resp;
  auto writer = stub_->Reconstruct(&ctx, &resp);
  v1::ReconstructRequest first;
  first.mutable_options()->set_method(v1::RECONSTRUCT_METHOD_POISSON);
  ASSERT_TRUE(writer->Write(first));
  writer->WritesDone();
  EXPECT_EQ(writer->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

}  // namespace
}  // namespace lightbone::reconstruct_service
