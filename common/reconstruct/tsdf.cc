// File: tsdf.cc
#include "common/reconstruct/tsdf.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include "absl/strings/str_cat.h"

namespace lightbone::reconstruct {
namespace {

// Per-pixel camera-frame points and normals of a depth image (normals: PCA of the 5x5
// neighbourhood restricted to depths within `max_dz` of the centre, toward the camera).
struct PixelGeometry {
  std::vector<Eigen::Vector3f> points, normals;
  std::vector<uint8_t> near_valid;  // no return but next to a return (8-neighbourhood)
};

PixelGeometry ComputePixelGeometry(const DepthImage& im, float max_dz) {
  const Intrinsics& k = im.intrinsics;
  const int w = k.width, h = k.height;
  PixelGeometry g;
  g.points.assign(size_t(w) * h, Eigen::Vector3f::Zero());
  g.normals.assign(size_t(w) * h, Eigen::Vector3f::Zero());
  g.near_valid.assign(size_t(w) * h, 0);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const float z = im.depth[size_t(v) * w + u];
      if (z > 0) {
        g.points[size_t(v) * w + u] =
            Eigen::Vector3f(float((u - k.cx) * z / k.fx), float((v - k.cy) * z / k.fy), z);
      }
    }
  }
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t id = size_t(v) * w + u;
      const float z = im.depth[id];
      if (z <= 0) {
        bool near = false;
        // A no-return pixel next to a return is unknown (grazing drop-outs at the
        // silhouette, which must not carve the object); farther ones see empty space.
        constexpr int kR = 1;
        for (int dv = -kR; dv <= kR && !near; ++dv) {
          for (int du = -kR; du <= kR && !near; ++du) {
            const int uu = u + du, vv = v + dv;
            if (uu >= 0 && vv >= 0 && uu < w && vv < h && im.depth[size_t(vv) * w + uu] > 0) {
              near = true;
            }
          }
        }
        g.near_valid[id] = near;
        continue;
      }
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      int n = 0;
      Eigen::Vector3d pts[25];
      for (int dv = -2; dv <= 2; ++dv) {
        for (int du = -2; du <= 2; ++du) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || vv < 0 || uu >= w || vv >= h) continue;
          const float zz = im.depth[size_t(vv) * w + uu];
          if (zz <= 0 || std::abs(zz - z) > max_dz) continue;
          pts[n] = g.points[size_t(vv) * w + uu].cast<double>();
          mean += pts[n++];
        }
      }
      Eigen::Vector3f normal;
      const Eigen::Vector3f p = g.points[id];
      if (n >= 4) {
        mean /= n;
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (int i = 0; i < n; ++i) cov += (pts[i] - mean) * (pts[i] - mean).transpose();
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
        es.computeDirect(cov);
        normal = es.eigenvectors().col(0).cast<float>().normalized();
      } else {
        normal = -p.normalized();
      }
      if (normal.dot(p) > 0) normal = -normal;
      g.normals[id] = normal;
    }
  }
  return g;
}

}  // namespace

absl::StatusOr<VoxelGrid> IntegrateTsdf(const std::vector<TsdfView>& views,
                                        const Eigen::Vector3d& lo_in, const Eigen::Vector3d& hi_in,
                                        const TsdfOptions& opt) {
  if (!(opt.voxel > 0) || !(opt.truncation > 0)) {
    return absl::InvalidArgumentError("TSDF voxel and truncation must be positive");
  }
  const double pad = opt.truncation + 2 * opt.voxel;
  const Eigen::Vector3d lo = lo_in.array() - pad, hi = hi_in.array() + pad;
  VoxelGrid grid;
  grid.origin = lo;
  grid.spacing = opt.voxel;
  double total = 1;
  for (int a = 0; a < 3; ++a) {
    const double n = std::ceil((hi[a] - lo[a]) / opt.voxel) + 1;
    if (!(n >= 2) || n > 4096) {
      return absl::ResourceExhaustedError(absl::StrCat("TSDF grid axis of ", n, " voxels"));
    }
    grid.dims[a] = int(n);
    total *= n;
  }
  if (total > 2e8) {
    return absl::ResourceExhaustedError(
        absl::StrCat("TSDF grid of ", total, " voxels (> 200 M): choose a larger voxel"));
  }
  const size_t nvox = size_t(total);
  std::vector<float> wsum(nvox, 0.f), dsum(nvox, 0.f);
  std::vector<uint8_t> empty(nvox, 0), occluded(nvox, 0);
  const float trunc = float(opt.truncation);
  const int nx = grid.dims[0], ny = grid.dims[1], nz = grid.dims[2];
  for (const TsdfView& view : views) {
    const DepthImage& im = *view.image;
    const Intrinsics& k = im.intrinsics;
    const int w = k.width, h = k.height;
    const PixelGeometry geo = ComputePixelGeometry(im, 4 * trunc);
    Eigen::Matrix4d cam_from_world = Eigen::Matrix4d::Identity();
    const Eigen::Matrix3d r = view.world_from_camera.topLeftCorner<3, 3>();
    cam_from_world.topLeftCorner<3, 3>() = r.transpose();
    cam_from_world.topRightCorner<3, 1>() = -r.transpose() * view.world_from_camera.topRightCorner<3, 1>();
    const Eigen::Matrix3f rc = cam_from_world.topLeftCorner<3, 3>().cast<float>();
    const Eigen::Vector3f tc = cam_from_world.topRightCorner<3, 1>().cast<float>();
    const Eigen::Vector3f step_x = rc.col(0) * float(opt.voxel);
    const float fx = float(k.fx), fy = float(k.fy), cx = float(k.cx), cy = float(k.cy);
    for (int kz = 0; kz < nz; ++kz) {
      for (int jy = 0; jy < ny; ++jy) {
        const Eigen::Vector3f row0 = (grid.origin + opt.voxel * Eigen::Vector3d(0, jy, kz)).cast<float>();
        Eigen::Vector3f pc = rc * row0 + tc;
        size_t id = grid.Index(0, jy, kz);
        for (int ix = 0; ix < nx; ++ix, ++id, pc += step_x) {
          const float z = pc.z();
          if (z <= 1e-6f) continue;
          const float uf = fx * pc.x() / z + cx, vf = fy * pc.y() / z + cy;
          if (!(uf > -0.5f && vf > -0.5f && uf < w - 0.5f && vf < h - 0.5f)) continue;
          const int u = int(uf + 0.5f), v = int(vf + 0.5f);
          const size_t pid = size_t(v) * w + u;
          const float d = im.depth[pid];
          if (d <= 0) {
            if (!geo.near_valid[pid]) empty[id] = 1;
            continue;
          }
          const float diff = d - z;
          if (diff > trunc) {
            empty[id] = 1;
            continue;
          }
          if (diff < -trunc) {  // behind a surface
            occluded[id] = 1;
            continue;
          }
          // Signed distance to the local tangent planes of the 2x2 pixels around the
          // projection, bilinearly weighted (only pixels on the same surface).
          const int u0 = std::clamp(int(std::floor(uf)), 0, w - 2);
          const int v0 = std::clamp(int(std::floor(vf)), 0, h - 2);
          const float au = std::clamp(uf - u0, 0.f, 1.f), av = std::clamp(vf - v0, 0.f, 1.f);
          float sw = 0, sd = 0, sc = 0;
          for (int c = 0; c < 4; ++c) {
            const int uu = u0 + (c & 1), vv = v0 + (c >> 1);
            const size_t q = size_t(vv) * w + uu;
            const float dq = im.depth[q];
            if (dq <= 0 || std::abs(dq - z) > trunc) continue;
            const float bw = ((c & 1) ? au : 1 - au) * ((c >> 1) ? av : 1 - av) + 1e-4f;
            const Eigen::Vector3f& n = geo.normals[q];
            sd += bw * n.dot(pc - geo.points[q]);
            sc += bw * std::abs(n.dot(pc.normalized()));
            sw += bw;
          }
          if (sw <= 0) continue;
          float sdf = sd / sw;
          const float cosine = std::max(sc / sw, 0.05f);
          if (sdf < -trunc) continue;
          sdf = std::min(sdf, trunc);
          // Curless-Levoy weight: the cosine between the ray and the normal.
          wsum[id] += cosine;
          dsum[id] += cosine * sdf;
        }
      }
    }
  }
  grid.values.assign(nvox, 0.f);
  const float unknown = opt.carve ? -trunc : std::numeric_limits<float>::quiet_NaN();
  for (size_t i = 0; i < nvox; ++i) {
    if (wsum[i] > 0) grid.values[i] = dsum[i] / wsum[i];
    else grid.values[i] = empty[i] || !occluded[i] ? trunc : unknown;
  }
  // Outer layer outside: the level set is closed inside the box.
  for (int kz = 0; kz < nz; ++kz) {
    for (int jy = 0; jy < ny; ++jy) {
      for (int ix = 0; ix < nx; ++ix) {
        if (ix == 0 || jy == 0 || kz == 0 || ix == nx - 1 || jy == ny - 1 || kz == nz - 1) {
          grid.values[grid.Index(ix, jy, kz)] = trunc;
        }
      }
    }
  }
  return grid;
}

absl::StatusOr<DepthImage> VirtualDepthImage(const std::vector<Eigen::Vector3f>& points,
                                             const std::vector<Eigen::Vector3f>& normals,
                                             double spacing, Eigen::Matrix4d* camera_from_scan) {
  if (points.empty() || !(spacing > 0)) return absl::InvalidArgumentError("empty point cloud");
  const bool with_normals = normals.size() == points.size();
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const auto& p : points) {
    if (p.norm() > 0) m += p.cast<double>().normalized();
  }
  if (m.norm() < 1e-9) return absl::InvalidArgumentError("point cloud surrounds its scanner");
  m.normalize();
  // Rotation taking m to +z.
  const Eigen::Matrix3d r =
      Eigen::Quaterniond::FromTwoVectors(m, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<Eigen::Vector3d> q(points.size());
  double max_tx = 0, max_ty = 0;
  std::vector<double> zs;
  for (size_t i = 0; i < points.size(); ++i) {
    q[i] = r * points[i].cast<double>();
    if (q[i].z() < 0.1 * q[i].norm()) {
      return absl::InvalidArgumentError(
          "point cloud spans more than a half space seen from its scanner (origin)");
    }
    max_tx = std::max(max_tx, std::abs(q[i].x() / q[i].z()));
    max_ty = std::max(max_ty, std::abs(q[i].y() / q[i].z()));
    zs.push_back(q[i].z());
  }
  std::nth_element(zs.begin(), zs.begin() + zs.size() / 2, zs.end());
  const double f = zs[zs.size() / 2] / (1.0 * spacing);
  DepthImage im;
  Intrinsics& k = im.intrinsics;
  k.fx = k.fy = f;
  k.width = int(std::ceil(2 * max_tx * f)) + 5;
  k.height = int(std::ceil(2 * max_ty * f)) + 5;
  if (k.width > 8192 || k.height > 8192) {
    return absl::InvalidArgumentError("point cloud too wide for a virtual depth image");
  }
  k.cx = (k.width - 1) / 2.0;
  k.cy = (k.height - 1) / 2.0;
  k.depth_scale = 1;
  im.depth.assign(size_t(k.width) * k.height, 0.f);
  std::vector<float> nearest(im.depth.size(), 0.f);  // z of the point kept per pixel
  for (size_t i = 0; i < q.size(); ++i) {
    const Eigen::Vector3d& p = q[i];
    const int u = int(std::lround(f * p.x() / p.z() + k.cx));
    const int v = int(std::lround(f * p.y() / p.z() + k.cy));
    if (u < 0 || v < 0 || u >= k.width || v >= k.height) continue;
    const size_t id = size_t(v) * k.width + u;
    if (nearest[id] != 0 && p.z() >= nearest[id]) continue;
    nearest[id] = float(p.z());
    double z = p.z();
    if (with_normals) {
      // The pixel centre's ray d (z = 1) meets the plane n.(x - p) = 0 at t = n.p / n.d.
      const Eigen::Vector3d n = r * normals[i].cast<double>();
      const Eigen::Vector3d d((u - k.cx) / f, (v - k.cy) / f, 1.0);
      const double nd = n.dot(d);
      if (std::abs(nd) > 0.2 * d.norm()) {
        const double t = n.dot(p) / nd;
        if (std::abs(t - p.z()) < 2 * spacing) z = t;
      }
    }
    im.depth[id] = float(z);
  }
  *camera_from_scan = Eigen::Matrix4d::Identity();
  camera_from_scan->topLeftCorner<3, 3>() = r;
  return im;
}

implicit::ScalarGrid ToScalarGrid(VoxelGrid grid) {
  implicit::ScalarGrid g;
  g.dims = grid.dims;
  g.origin = grid.origin;
  g.spacing = grid.spacing;
  g.values = std::move(grid.values);  // both x fastest, then y, then z
  return g;
}

absl::StatusOr<mesh::TriangleMesh> ExtractTsdfSurface(VoxelGrid grid) {
  implicit::IsosurfaceOptions o;
  o.inside_is_greater = false;  // negative behind the surface
  return implicit::ExtractIsosurface(ToScalarGrid(std::move(grid)), 0.0, o);
}

}  // namespace lightbone::reconstruct
