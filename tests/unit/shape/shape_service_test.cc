#include <grpcpp/grpcpp.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "common/implicit/rbf.h"
#include "common/mesh/mesh_io.h"
#include "common/service/server.h"
#include "gtest/gtest.h"
#include "lightbone/v1/shape.grpc.pb.h"
#include "services/shape/service.h"
#include "tests/util/test_data.h"

namespace lightbone::shape {
namespace {

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << lightbone::testing::MissingDataHint(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

v1::MeshFile CgalFile(const std::string& name) {
  v1::MeshFile f;
  f.set_data(ReadAll(lightbone::testing::CgalMesh(name)));
  f.set_filename(name);
  return f;
}

bool IsPng(const std::string& bytes) {
  return bytes.size() > 8 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
}

class ShapeServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    service::ServerOptions options;
    options.name = "shape-test";
    options.address = "127.0.0.1:0";
    auto started = service::StartServer(options, {&service_});
    ASSERT_TRUE(started.ok()) << started.status();
    server_ = std::move(started->server);
    stub_ = v1::ShapeService::NewStub(grpc::CreateChannel(
        "127.0.0.1:" + std::to_string(started->port), grpc::InsecureChannelCredentials()));
  }
  void TearDown() override { server_->Shutdown(std::chrono::system_clock::now()); }

  ShapeServiceImpl service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::ShapeService::Stub> stub_;
};

TEST_F(ShapeServiceTest, FitImplicitReturnsStatsClosedLevelSetAndCrossSections) {
  v1::FitImplicitRequest req;
  *req.mutable_mesh() = CgalFile("pig.off");
  req.add_mesh_levels(0);
  req.add_mesh_levels(1.0);
  req.set_grid_resolution(48);
  req.set_cross_section_size(64);
  v1::FitImplicitResponse resp;
  grpc::ClientContext ctx;
  const grpc::Status s = stub_->FitImplicit(&ctx, req, &resp);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(resp.stats().solver(), "dense");
  EXPECT_EQ(resp.stats().constraints(),
            resp.stats().vertices_used() + resp.stats().normal_constraints());
  EXPECT_LT(resp.stats().max_abs_surface_value(), 0.1);
  ASSERT_EQ(resp.meshes_size(), 2);
  for (const auto& m : resp.meshes()) {
    EXPECT_TRUE(m.closed_manifold()) << "level " << m.level();
    auto parsed = mesh::LoadMeshFromMemory(m.off(), "level.off");
    ASSERT_TRUE(parsed.ok()) << parsed.status();
    EXPECT_EQ(parsed->faces.size(), m.face_count());
  }
  // The inner level set (f = 1) lies inside the surface: fewer faces.
  EXPECT_LT(resp.meshes(1).face_count(), resp.meshes(0).face_count());
  ASSERT_EQ(resp.cross_sections_size(), 3);
  for (const auto& cs : resp.cross_sections()) EXPECT_TRUE(IsPng(cs.png()));
}

TEST_F(ShapeServiceTest, FitImplicitStreamReportsProgressThenTheResult) {
  v1::FitImplicitRequest req;
  *req.mutable_mesh() = CgalFile("bull.off");
  req.mutable_rbf()->set_solver(v1::RBF_SOLVER_PARTITION_OF_UNITY);
  grpc::ClientContext ctx;
  auto reader = stub_->FitImplicitStream(&ctx, req);
  v1::FitImplicitEvent ev;
  int progress = 0, results = 0;
  double last = -1;
  while (reader->Read(&ev)) {
    if (ev.has_progress()) {
      ++progress;
      EXPECT_GE(ev.progress().fraction(), last);
      last = ev.progress().fraction();
      EXPECT_EQ(results, 0) << "progress after the result";
    }
    if (ev.has_result()) {
      ++results;
      EXPECT_EQ(ev.result().stats().solver(), "pu");
      EXPECT_GT(ev.result().stats().blocks(), 10u);
    }
  }
  ASSERT_TRUE(reader->Finish().ok());
  EXPECT_GE(progress, 2);
  EXPECT_EQ(results, 1);
}

TEST_F(ShapeServiceTest, EvaluateMatchesTheLibraryFit) {
  auto pig = mesh::LoadMeshFile(lightbone::testing::CgalMesh("pig.off"));
  ASSERT_TRUE(pig.ok());
  auto lib = implicit::FitRbf(*pig, {});
  ASSERT_TRUE(lib.ok());
  v1::EvaluateRequest req;
  *req.mutable_mesh() = CgalFile("pig.off");
  req.set_want_gradients(true);
  std::vector<Eigen::Vector3d> pts;
  for (size_t i = 0; i < pig->vertices.size(); i += 40) {
    const auto& v = pig->vertices[i];
    pts.push_back(Eigen::Vector3d(v[0], v[1], v[2]) * 0.9 + lib->frame().centre * 0.1);
  }
  for (const auto& p : pts)
    for (int a = 0; a < 3; ++a) req.add_points(p[a]);
  v1::EvaluateResponse resp;
  grpc::ClientContext ctx;
  const grpc::Status s = stub_->Evaluate(&ctx, req, &resp);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(resp.values_size(), static_cast<int>(pts.size()));
  ASSERT_EQ(resp.gradients_size(), 3 * static_cast<int>(pts.size()));
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_NEAR(resp.values(i), lib->Value(pts[i]), 1e-9 * std::max(1.0, std::abs(resp.values(i))));
    const Eigen::Vector3d g = lib->Gradient(pts[i]);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(resp.gradients(3 * i + a), g[a], 1e-6 * std::max(1.0, g.norm()));
  }
}

TEST_F(ShapeServiceTest, BadInputIsInvalidArgument) {
  auto code = [&](auto call) {
    grpc::ClientContext ctx;
    return call(&ctx).error_code();
  };
  v1::FitImplicitResponse fr;
  v1::FitImplicitRequest empty;
  EXPECT_EQ(code([&](grpc::ClientContext* c) { return stub_->FitImplicit(c, empty, &fr); }),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::FitImplicitRequest garbage;
  garbage.mutable_mesh()->set_data("this is not a mesh");
  garbage.mutable_mesh()->set_filename("x.off");
  EXPECT_EQ(code([&](grpc::ClientContext* c) { return stub_->FitImplicit(c, garbage, &fr); }),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::FitImplicitRequest bad_grid;
  *bad_grid.mutable_mesh() = CgalFile("pig.off");
  bad_grid.add_mesh_levels(0);
  bad_grid.set_grid_resolution(5);
  EXPECT_EQ(code([&](grpc::ClientContext* c) { return stub_->FitImplicit(c, bad_grid, &fr); }),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::FitImplicitRequest bad_lambda;
  *bad_lambda.mutable_mesh() = CgalFile("pig.off");
  bad_lambda.mutable_rbf()->set_lambda(-1);
  grpc::ClientContext ctx;
  const grpc::Status s = stub_->FitImplicit(&ctx, bad_lambda, &fr);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("lambda"), std::string::npos) << s.error_message();

  v1::EvaluateResponse er;
  v1::EvaluateRequest odd;
  *odd.mutable_mesh() = CgalFile("pig.off");
  odd.add_points(1);
  odd.add_points(2);
  EXPECT_EQ(code([&](grpc::ClientContext* c) { return stub_->Evaluate(c, odd, &er); }),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::EvaluateRequest nan = odd;
  nan.add_points(std::nan(""));
  EXPECT_EQ(code([&](grpc::ClientContext* c) { return stub_->Evaluate(c, nan, &er); }),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::SilhouetteRequest zero_view;
  *zero_view.mutable_mesh() = CgalFile("pig.off");
  v1::SilhouetteResponse sr;
  EXPECT_EQ(code([&](grpc::ClientContext* c) { return stub_->Silhouette(c, zero_view, &sr); }),
            grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(ShapeServiceTest, DeadlineStopsALongFit) {
  v1::FitImplicitRequest req;
  *req.mutable_mesh() = CgalFile("armadillo.off");
  req.mutable_rbf()->set_solver(v1::RBF_SOLVER_PARTITION_OF_UNITY);
  req.add_mesh_levels(0);
  req.set_grid_resolution(384);
  v1::FitImplicitResponse resp;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(300));
  const grpc::Status s = stub_->FitImplicit(&ctx, req, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << s.error_message();
}

// blade.off's walls are thinner than the dense fit's normal offset: the RBF skeleton
// falls back to the partition-of-unity fit and says so; asked for the dense solver
// explicitly, the service answers with the dense fit's error instead.
TEST_F(ShapeServiceTest, SkeletonOfThinWallsReportsThePartitionOfUnityFallback) {
  v1::ExtractSkeletonRequest sk;
  *sk.mutable_mesh() = CgalFile("blade.off");
  sk.set_method(v1::SKELETON_METHOD_RBF);
  sk.set_png_size(64);
  sk.set_quality_samples(2000);
  v1::ExtractSkeletonResponse skr;
  grpc::ClientContext c1;
  grpc::Status s = stub_->ExtractSkeleton(&c1, sk, &skr);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_TRUE(skr.pu_fallback());
  EXPECT_EQ(skr.implicit_solver(), "pu");
  EXPECT_GE(skr.quality().inside_fraction(), 0.999);
  EXPECT_GE(skr.quality().end_points(), 2);

  sk.mutable_rbf()->set_solver(v1::RBF_SOLVER_DENSE);
  v1::ExtractSkeletonResponse dense;
  grpc::ClientContext c2;
  s = stub_->ExtractSkeleton(&c2, sk, &dense);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << s.error_message();
  EXPECT_NE(s.error_message().find("numerically singular"), std::string::npos) << s.error_message();

  // A closed animal keeps the dense fit.
  *sk.mutable_mesh() = CgalFile("pig.off");
  sk.clear_rbf();
  sk.set_skip_quality(true);
  v1::ExtractSkeletonResponse pig;
  grpc::ClientContext c3;
  s = stub_->ExtractSkeleton(&c3, sk, &pig);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_FALSE(pig.pu_fallback());
  EXPECT_EQ(pig.implicit_solver(), "dense");
}

TEST_F(ShapeServiceTest, SkeletonAndSurfaceFeatures) {
  v1::ExtractSkeletonRequest sk;
  *sk.mutable_mesh() = CgalFile("pig.off");
  sk.set_method(v1::SKELETON_METHOD_RBF);
  sk.set_png_size(128);
  sk.set_quality_samples(2000);
  v1::ExtractSkeletonResponse skr;
  grpc::ClientContext c1;
  grpc::Status s = stub_->ExtractSkeleton(&c1, sk, &skr);
  if (s.error_code() != grpc::StatusCode::UNIMPLEMENTED) {
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(skr.method(), "rbf");
    EXPECT_GT(skr.node_count(), 1u);
    EXPECT_NE(skr.json().find("\"nodes\""), std::string::npos);
    EXPECT_NE(skr.maya_ascii().find("createNode joint"), std::string::npos);
    EXPECT_TRUE(IsPng(skr.png()));
    EXPECT_GT(skr.quality().inside_fraction(), 0.5);
    EXPECT_LE(skr.quality().inside_fraction(), 1.0);
    EXPECT_EQ(skr.quality().genus(), 0);
  }
  v1::CurvatureRequest cr;
  *cr.mutable_mesh() = CgalFile("sphere.off");
  v1::CurvatureResponse crr;
  grpc::ClientContext c2;
  s = stub_->Curvature(&c2, cr, &crr);
  if (s.error_code() != grpc::StatusCode::UNIMPLEMENTED) {
    ASSERT_TRUE(s.ok()) << s.error_message();
    auto sphere = mesh::LoadMeshFile(lightbone::testing::CgalMesh("sphere.off"));
    ASSERT_TRUE(sphere.ok());
    EXPECT_EQ(crr.mean_size(), static_cast<int>(sphere->vertices.size()));
    // A sphere of radius r: |H| = 1/r and K = 1/r^2 everywhere.
    const auto& v = sphere->vertices[0];
    const double r = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    EXPECT_NEAR(crr.mean_abs_mean(), 1 / r, 0.1 / r);
    EXPECT_NEAR(crr.mean_gaussian(), 1 / (r * r), 0.2 / (r * r));
  }
  v1::SilhouetteRequest sr;
  *sr.mutable_mesh() = CgalFile("pig.off");
  sr.set_view_z(-1);
  sr.set_size(128);
  v1::SilhouetteResponse srr;
  grpc::ClientContext c3;
  s = stub_->Silhouette(&c3, sr, &srr);
  if (s.error_code() != grpc::StatusCode::UNIMPLEMENTED) {
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_GT(srr.edges_size(), 20);
    EXPECT_TRUE(IsPng(srr.png()));
  }
}

}  // namespace
}  // namespace lightbone::shape
