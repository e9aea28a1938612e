// File: renderer.cc
//
// Renderer: silhouettes by Lightbone's scan converter (silhouette_raster.h), with an
// OSMesa (Mesa's llvmpipe) path kept as the reference; thumbnails by OSMesa.
//
// OSMesa silhouettes: the mesh is uploaded once per call into a vertex and an index
// buffer object; the views are drawn as tiles (up to kMaxTilesPerSide^2 viewports of
// size x size) of one large framebuffer, so a batch of views costs one clear and one
// glFinish; each tile is copied out of OSMesa's color buffer (our own memory, rows
// top-down with OSMESA_Y_UP = 0). No lighting, depth test, blending or culling.
//
// Measured CPU (getrusage-style process time, so llvmpipe's threads count) for 100
// views of 256^2, on the shared 2-core machine under load: OSMesa 135 ms for bed1.obj
// (6.3k triangles) and 1.3-1.6 s for armadillo (52k) whatever LP_NUM_THREADS (0, 1, 2:
// llvmpipe's per-triangle cost dominates, threads only move it around; the default is
// kept). The scan converter: 12 ms pig (0.9k), 25 ms bed1, 20 ms elephant (5.6k),
// 145 ms armadillo, 400 ms for a 187k-triangle tree; so it draws the descriptor's
// silhouettes, and OSMesa the thumbnails (a few ms each).
//
// Camera for direction d (pointing from the object to the camera): orthographic, x/y
// volume [-1,1]^2, axes from ViewBasis. Depth is not tested, so the depth range is made
// generous ([-4,4]) so that no part of a mesh slightly outside the unit sphere is clipped.
#define GL_GLEXT_PROTOTYPES 1
#include "common/render/renderer.h"


#include <GL/gl.h>
#include <GL/glext.h>
#include <GL/osmesa.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "absl/strings/str_cat.h"
#include "common/render/silhouette_raster.h"
#include "opencv2/core.hpp"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"

namespace lightbone::render {
namespace {

constexpr int kMaxTilesPerSide = 10;
constexpr int kMinSilhouetteSize = 8;
constexpr int kMaxSilhouetteSize = 2048;

using mesh::Vec3;

Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
float Dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 Normalized(const Vec3& a) {
  const float n = std::sqrt(Dot(a, a));
  return {a[0] / n, a[1] / n, a[2] / n};
}

// Column-major modelview matrix for an orthographic camera along `d` (unit): eye x =
// right, eye y = up, eye z = d (the camera looks down -z toward the origin).
void ViewMatrix(const Vec3& d, float m[16]) {
  Vec3 right, up;
  ViewBasis(d, &right, &up);
  const Vec3 rows[3] = {right, up, d};
  std::memset(m, 0, 16 * sizeof(float));
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m[c * 4 + r] = rows[r][c];
  }
  m[15] = 1;
}

}  // namespace

struct Renderer::Impl {
  OSMesaContext ctx = nullptr;
  std::vector<uint8_t> color;  // RGBA framebuffer handed to OSMesa
  int fb_width = 0;
  int fb_height = 0;
  GLuint buffers[2] = {0, 0};  // vertex, index

  ~Impl() {
    if (ctx != nullptr) {
      if (buffers[0] != 0 && MakeCurrent(1, 1)) glDeleteBuffers(2, buffers);
      OSMesaDestroyContext(ctx);
    }
  }

  // Binds the context to a framebuffer of at least w x h (exactly w x h: OSMesa uses
  // the whole buffer as the window).
  bool MakeCurrent(int w, int h) {
    if (w != fb_width || h != fb_height || OSMesaGetCurrentContext() != ctx) {
      color.assign(size_t(w) * h * 4, 0);
      if (!OSMesaMakeCurrent(ctx, color.data(), GL_UNSIGNED_BYTE, w, h)) return false;
      // Row 0 of our buffer is the top of the image.
      OSMesaPixelStore(OSMESA_Y_UP, 0);
      fb_width = w;
      fb_height = h;
      if (buffers[0] == 0) glGenBuffers(2, buffers);
    }
    return true;
  }
};

absl::StatusOr<std::unique_ptr<Renderer>> Renderer::Create() {
  auto impl = std::make_unique<Impl>();
  impl->ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (impl->ctx == nullptr) {
    return absl::UnavailableError("OSMesa could not create an RGBA context");
  }
  if (!impl->MakeCurrent(16, 16)) {
    return absl::UnavailableError("OSMesa could not bind a framebuffer");
  }
  return std::unique_ptr<Renderer>(new Renderer(std::move(impl)));
}

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Renderer::~Renderer() = default;

namespace {

// Checks the arguments shared by both silhouette paths; unit directions into `dirs`.
absl::Status CheckSilhouetteArgs(const mesh::TriangleMesh& mesh,
                                 const std::vector<mesh::Vec3>& view_dirs, int size,
                                 std::vector<Vec3>* dirs) {
  if (size < kMinSilhouetteSize || size > kMaxSilhouetteSize) {
    return absl::InvalidArgumentError(absl::StrCat("silhouette size ", size, " outside [",
                                                   kMinSilhouetteSize, ", ",
                                                   kMaxSilhouetteSize, "]"));
  }
  constexpr size_t kMaxOutputBytes = size_t(1) << 30;
  if (view_dirs.size() > kMaxOutputBytes / (size_t(size) * size)) {
    return absl::ResourceExhaustedError(absl::StrCat(
        view_dirs.size(), " views of ", size, "x", size, " exceed the 1 GiB output limit"));
  }
  if (absl::Status s = mesh::Validate(mesh); !s.ok()) return s;
  dirs->clear();
  dirs->reserve(view_dirs.size());
  for (size_t i = 0; i < view_dirs.size(); ++i) {
    const Vec3& d = view_dirs[i];
    const float n = std::sqrt(Dot(d, d));
    if (!std::isfinite(n) || n < 1e-6f) {
      return absl::InvalidArgumentError(
          absl::StrCat("view direction ", i, " is zero or not finite"));
    }
    dirs->push_back({d[0] / n, d[1] / n, d[2] / n});
  }
  return absl::OkStatus();
}

struct DepthSums {
  size_t covered = 0;
  double sum = 0, sum2 = 0;
};

// Covered pixels of `image` and the sums of depth and squared depth over them, within the
// pixel box {x0, x1, y0, y1} outside which nothing was drawn; the box of `z` (float bits,
// RasterizeSilhouettesWithDepth) is set back to 0 on the way (ready for the next view). The depth buffer is 0 wherever no triangle
// was drawn, so its plain sums are the covered pixels' sums. Each row is summed in float
// (at most size / 4 values per lane) and added into double, which keeps the error far
// below one quantization step.
DepthSums SumAndClearDepth(const uint8_t* image, int32_t* z, int size, const int* box) {
  DepthSums out;
  const int x0 = box[0], x1 = box[1];
  if (x0 > x1) return out;
  for (int y = box[2]; y <= box[3]; ++y) {
    const uint8_t* irow = image + size_t(y) * size;
    int32_t* row = z + size_t(y) * size;
    int x = x0;
    double rs = 0, rs2 = 0;
    size_t covered = 0;
#if defined(__SSE2__)
    __m128i count = _mm_setzero_si128();
    for (int k = x0; k + 16 <= x1 + 1; k += 16) {
      count = _mm_add_epi64(count, _mm_sad_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(
                                                    irow + k)),
                                                _mm_setzero_si128()));
    }
    alignas(16) uint64_t c[2];
    _mm_store_si128(reinterpret_cast<__m128i*>(c), count);
    covered = size_t((c[0] + c[1]) / 255);
    for (int k = x0 + (x1 + 1 - x0) / 16 * 16; k <= x1; ++k) covered += irow[k] != 0;
    __m128 s = _mm_setzero_ps(), s2 = _mm_setzero_ps();
    const __m128i zero = _mm_setzero_si128();
    for (; x + 4 <= x1 + 1; x += 4) {
      __m128i* at = reinterpret_cast<__m128i*>(row + x);
      const __m128 v = _mm_castsi128_ps(_mm_loadu_si128(at));
      _mm_storeu_si128(at, zero);
      s = _mm_add_ps(s, v);
      s2 = _mm_add_ps(s2, _mm_mul_ps(v, v));
    }
    alignas(16) float a[4], b[4];
    _mm_store_ps(a, s);
    _mm_store_ps(b, s2);
    rs = double(a[0]) + a[1] + a[2] + a[3];
    rs2 = double(b[0]) + b[1] + b[2] + b[3];
#else
    for (int k = x0; k <= x1; ++k) covered += irow[k] != 0;
#endif
    for (; x <= x1; ++x) {
      float v;
      std::memcpy(&v, row + x, sizeof v);
      rs += v;
      rs2 += double(v) * v;
      row[x] = 0;
    }
    out.covered += covered;
    out.sum += rs;
    out.sum2 += rs2;
  }
  return out;
}

}  // namespace

absl::Status Renderer::RenderSilhouettes(const mesh::TriangleMesh& mesh,
                                         const std::vector<mesh::Vec3>& view_dirs, int size,
                                         std::vector<uint8_t>* out,
                                         std::vector<float>* depth_stats) {
  std::vector<Vec3> dirs;
  if (absl::Status s = CheckSilhouetteArgs(mesh, view_dirs, size, &dirs); !s.ok()) return s;
  const size_t image_bytes = size_t(size) * size;
  out->assign(dirs.size() * image_bytes, 0);
  if (depth_stats != nullptr) depth_stats->assign(2 * dirs.size(), 0.f);
  if (dirs.empty()) return absl::OkStatus();
  // Closed, consistently oriented meshes (most scanned and CAD solids) need only the
  // triangles facing one way: half the work. The front faces (normal toward the camera
  // once the orientation is known from the signed volume) also carry the nearest surface,
  // so the depth buffer comes from the same triangles.
  Cull cull = Cull::kNone;
  if (IsClosedOriented(mesh)) {
    cull = SignedVolume6(mesh) >= 0 ? Cull::kFacingAway : Cull::kFacingCamera;
  }
  std::vector<int32_t> scratch;
  // Zero once; each view clears what it drew (SumAndClearDepth).
  std::vector<int32_t> zbuffer(depth_stats != nullptr ? image_bytes : 0, 0);
  // One view per pass over the faces. Measured: 4 per pass was no better overall
  // (armadillo -15 %, a 187k-triangle tree +14 %, small meshes equal): one keeps each
  // view's image hot in cache.
  for (size_t view = 0; view < dirs.size(); ++view) {
    uint8_t* image = out->data() + view * image_bytes;
    if (depth_stats == nullptr) {
      RasterizeSilhouettesWithDepth(mesh, &dirs[view], 1, size, cull, &image, nullptr, &scratch,
                                    nullptr);
      continue;
    }
    int32_t* z = zbuffer.data();
    int box[4];
    RasterizeSilhouettesWithDepth(mesh, &dirs[view], 1, size, cull, &image, &z, &scratch, box);
    const DepthSums sums = SumAndClearDepth(image, z, size, box);
    if (sums.covered == 0) continue;
    const double mean = sums.sum / double(sums.covered);
    (*depth_stats)[2 * view] = static_cast<float>(mean);
    (*depth_stats)[2 * view + 1] = static_cast<float>(
        std::sqrt(std::max(0.0, sums.sum2 / double(sums.covered) - mean * mean)));
  }
  return absl::OkStatus();
}

absl::Status Renderer::RenderSilhouettesOsMesa(const mesh::TriangleMesh& mesh,
                                               const std::vector<mesh::Vec3>& view_dirs,
                                               int size, std::vector<uint8_t>* out) {
  std::vector<Vec3> dirs;
  if (absl::Status s = CheckSilhouetteArgs(mesh, view_dirs, size, &dirs); !s.ok()) return s;
  out->assign(dirs.size() * size_t(size) * size, 0);
  if (dirs.empty()) return absl::OkStatus();

  const int per_side = std::max(1, std::min(kMaxTilesPerSide, kMaxSilhouetteSize / size));
  const int per_batch = per_side * per_side;
  const int batch_views = std::min<int>(per_batch, dirs.size());
  const int cols = std::min(per_side, batch_views);
  const int rows = (batch_views + cols - 1) / cols;
  const int fb_w = cols * size;
  const int fb_h = rows * size;
  if (!impl_->MakeCurrent(fb_w, fb_h)) {
    return absl::InternalError(absl::StrCat("OSMesa could not bind a ", fb_w, "x", fb_h,
                                            " framebuffer"));
  }

  glDisable(GL_LIGHTING);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  glDisable(GL_DITHER);
  glShadeModel(GL_FLAT);
  glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
  glEnable(GL_SCISSOR_TEST);
  glClearColor(0, 0, 0, 0);
  glColor4f(1, 1, 1, 1);
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glOrtho(-1, 1, -1, 1, -4, 4);
  glMatrixMode(GL_MODELVIEW);

  glBindBuffer(GL_ARRAY_BUFFER, impl_->buffers[0]);
  glBufferData(GL_ARRAY_BUFFER, mesh.vertices.size() * sizeof(Vec3), mesh.vertices.data(),
               GL_STATIC_DRAW);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, impl_->buffers[1]);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, mesh.faces.size() * sizeof(mesh::Face),
               mesh.faces.data(), GL_STATIC_DRAW);
  glEnableClientState(GL_VERTEX_ARRAY);
  glVertexPointer(3, GL_FLOAT, 0, nullptr);
  const GLsizei index_count = static_cast<GLsizei>(mesh.faces.size() * 3);

  const size_t image_bytes = size_t(size) * size;
  for (size_t first = 0; first < dirs.size(); first += per_batch) {
    const size_t count = std::min<size_t>(per_batch, dirs.size() - first);
    glScissor(0, 0, fb_w, fb_h);
    glClear(GL_COLOR_BUFFER_BIT);
    for (size_t i = 0; i < count; ++i) {
      // Tile (tx, ty) in image coordinates (ty = 0 is the top row of tiles); GL's
      // viewport origin is the bottom-left corner.
      const int tx = int(i) % cols;
      const int ty = int(i) / cols;
      const int gl_y = fb_h - (ty + 1) * size;
      glViewport(tx * size, gl_y, size, size);
      glScissor(tx * size, gl_y, size, size);
      float m[16];
      ViewMatrix(dirs[first + i], m);
      glLoadMatrixf(m);
      glDrawElements(GL_TRIANGLES, index_count, GL_UNSIGNED_INT, nullptr);
    }
    glFinish();
    // With OSMESA_Y_UP = 0 the buffer's first row is the image's top row.
    const uint8_t* fb = impl_->color.data();
    for (size_t i = 0; i < count; ++i) {
      const int tx = int(i) % cols;
      const int ty = int(i) / cols;
      uint8_t* dst = out->data() + (first + i) * image_bytes;
      for (int y = 0; y < size; ++y) {
        const uint8_t* src = fb + (size_t(ty * size + y) * fb_w + size_t(tx) * size) * 4;
        uint8_t* row = dst + size_t(y) * size;
        for (int x = 0; x < size; ++x) row[x] = src[4 * x];
      }
    }
  }
  glDisableClientState(GL_VERTEX_ARRAY);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, 0);
  // Free the mesh's copy inside the driver.
  glBindBuffer(GL_ARRAY_BUFFER, impl_->buffers[0]);
  glBufferData(GL_ARRAY_BUFFER, 0, nullptr, GL_STATIC_DRAW);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, impl_->buffers[1]);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, 0, nullptr, GL_STATIC_DRAW);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, 0);
  glDisable(GL_SCISSOR_TEST);
  if (GLenum err = glGetError(); err != GL_NO_ERROR) {
    return absl::InternalError(absl::StrCat("OpenGL error 0x", absl::Hex(err),
                                            " while rendering silhouettes"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> Renderer::RenderThumbnailPng(const mesh::TriangleMesh& mesh,
                                                         int size) {
  if (size < 16 || size > 1024) {
    return absl::InvalidArgumentError(
        absl::StrCat("thumbnail size ", size, " outside [16, 1024]"));
  }
  if (absl::Status s = mesh::Validate(mesh); !s.ok()) return s;
  // 3/4 view from above: azimuth 45 degrees, elevation about 30 degrees, world +Y up.
  const Vec3 view_dir = Normalized({0.62f, 0.5f, 0.62f});
  float m[16];
  ViewMatrix(view_dir, m);
  // Frame the mesh's own extent in that view: its projected bounding rectangle, made
  // square, with a small margin; depth from its extent along the view direction.
  constexpr float kInf = std::numeric_limits<float>::infinity();
  float lo[3] = {kInf, kInf, kInf};
  float hi[3] = {-kInf, -kInf, -kInf};
  for (const mesh::Face& f : mesh.faces) {
    for (uint32_t i : f) {
      const Vec3& p = mesh.vertices[i];
      for (int r = 0; r < 3; ++r) {
        const float e = m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2];
        lo[r] = std::min(lo[r], e);
        hi[r] = std::max(hi[r], e);
      }
    }
  }
  const float cx = 0.5f * (lo[0] + hi[0]);
  const float cy = 0.5f * (lo[1] + hi[1]);
  float half = 0.5f * std::max(hi[0] - lo[0], hi[1] - lo[1]) * 1.06f;
  if (!(half > 0)) half = 1;
  const float depth = std::max(hi[2] - lo[2], half) + 1;

  // Unindexed triangles with flat face normals (so no averaging across creases).
  std::vector<float> pos;
  std::vector<float> nrm;
  pos.reserve(mesh.faces.size() * 9);
  nrm.reserve(mesh.faces.size() * 9);
  for (const mesh::Face& f : mesh.faces) {
    const Vec3& p0 = mesh.vertices[f[0]];
    const Vec3& p1 = mesh.vertices[f[1]];
    const Vec3& p2 = mesh.vertices[f[2]];
    Vec3 n = Cross({p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]},
                   {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]});
    const float len = std::sqrt(Dot(n, n));
    if (!(len > 0)) continue;  // degenerate: invisible anyway
    n = {n[0] / len, n[1] / len, n[2] / len};
    for (const Vec3* p : {&p0, &p1, &p2}) {
      pos.insert(pos.end(), p->begin(), p->end());
      nrm.insert(nrm.end(), n.begin(), n.end());
    }
  }

  if (!impl_->MakeCurrent(size, size)) {
    return absl::InternalError("OSMesa could not bind the thumbnail framebuffer");
  }
  glViewport(0, 0, size, size);
  glDisable(GL_SCISSOR_TEST);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glShadeModel(GL_FLAT);
  glClearColor(1, 1, 1, 1);
  glClearDepth(1);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  const float zc = 0.5f * (lo[2] + hi[2]);
  glOrtho(cx - half, cx + half, cy - half, cy + half, -zc - depth, -zc + depth);
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();

  // Lights are given in eye coordinates (identity modelview): a key light from the
  // upper left front and a weaker fill from the right.
  glEnable(GL_LIGHTING);
  glEnable(GL_NORMALIZE);
  glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, GL_TRUE);
  const GLfloat ambient[] = {0.25f, 0.25f, 0.25f, 1};
  glLightModelfv(GL_LIGHT_MODEL_AMBIENT, ambient);
  const GLfloat key_pos[] = {-0.4f, 0.6f, 1.0f, 0};
  const GLfloat key_col[] = {0.75f, 0.75f, 0.75f, 1};
  const GLfloat fill_pos[] = {0.8f, -0.2f, 0.6f, 0};
  const GLfloat fill_col[] = {0.3f, 0.3f, 0.3f, 1};
  const GLfloat black[] = {0, 0, 0, 1};
  glEnable(GL_LIGHT0);
  glLightfv(GL_LIGHT0, GL_POSITION, key_pos);
  glLightfv(GL_LIGHT0, GL_DIFFUSE, key_col);
  glLightfv(GL_LIGHT0, GL_SPECULAR, black);
  glLightfv(GL_LIGHT0, GL_AMBIENT, black);
  glEnable(GL_LIGHT1);
  glLightfv(GL_LIGHT1, GL_POSITION, fill_pos);
  glLightfv(GL_LIGHT1, GL_DIFFUSE, fill_col);
  glLightfv(GL_LIGHT1, GL_SPECULAR, black);
  glLightfv(GL_LIGHT1, GL_AMBIENT, black);
  const GLfloat grey[] = {0.8f, 0.8f, 0.8f, 1};
  glMaterialfv(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE, grey);
  glMaterialfv(GL_FRONT_AND_BACK, GL_SPECULAR, black);
  glLoadMatrixf(m);

  if (!pos.empty()) {
    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_NORMAL_ARRAY);
    glVertexPointer(3, GL_FLOAT, 0, pos.data());
    glNormalPointer(GL_FLOAT, 0, nrm.data());
    glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(pos.size() / 3));
    glDisableClientState(GL_NORMAL_ARRAY);
    glDisableClientState(GL_VERTEX_ARRAY);
  }
  glFinish();
  glDisable(GL_LIGHTING);
  glDisable(GL_LIGHT0);
  glDisable(GL_LIGHT1);
  glDisable(GL_NORMALIZE);
  glDisable(GL_DEPTH_TEST);
  if (GLenum err = glGetError(); err != GL_NO_ERROR) {
    return absl::InternalError(absl::StrCat("OpenGL error 0x", absl::Hex(err),
                                            " while rendering the thumbnail"));
  }

  cv::Mat rgba(size, size, CV_8UC4, impl_->color.data());
  cv::Mat bgr;
  cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
  std::vector<uint8_t> png;
  try {
    if (!cv::imencode(".png", bgr, png)) {
      return absl::InternalError("PNG encoding of the thumbnail failed");
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("PNG encoding failed: ", e.what()));
  }
  return std::string(png.begin(), png.end());
}

absl::StatusOr<Renderer*> ThreadRenderer() {
  thread_local std::unique_ptr<Renderer> renderer;
  if (renderer == nullptr) {
    absl::StatusOr<std::unique_ptr<Renderer>> r = Renderer::Create();
    if (!r.ok()) return r.status();
    renderer = std::move(r).value();
  }
  return renderer.get();
}

}  // namespace lightbone::render
