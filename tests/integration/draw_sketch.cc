// draw_sketch: writes a hand-drawn-like sketch PNG for the integration tests, the way a
// user would draw one in a paint program: dark filled strokes on a white canvas.
//   draw_sketch OUT.png chair|table|disc [SIZE]
// chair: side view (seat, backrest, two legs); table: top board and two legs; disc: a
// filled circle. Exits 2 with a message on bad arguments.
#include <cstdio>
#include <cstdlib>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s OUT.png chair|table|disc [SIZE]\n", argv[0]);
    return 2;
  }
  const std::string out = argv[1], shape = argv[2];
  const int n = argc > 3 ? std::atoi(argv[3]) : 256;
  if (n < 32 || n > 4096) {
    std::fprintf(stderr, "SIZE must be 32..4096\n");
    return 2;
  }
  cv::Mat img(n, n, CV_8UC1, cv::Scalar(255));
  const cv::Scalar ink(0);
  auto box = [&](double x0, double y0, double x1, double y1) {
    cv::rectangle(img, cv::Point(static_cast<int>(x0 * n), static_cast<int>(y0 * n)),
                  cv::Point(static_cast<int>(x1 * n), static_cast<int>(y1 * n)), ink, cv::FILLED,
                  cv::LINE_AA);
  };
  if (shape == "chair") {
    box(0.30, 0.10, 0.38, 0.90);  // backrest and back leg
    box(0.30, 0.52, 0.72, 0.60);  // seat
    box(0.64, 0.52, 0.72, 0.90);  // front leg
  } else if (shape == "table") {
    box(0.10, 0.30, 0.90, 0.38);  // top
    box(0.15, 0.30, 0.22, 0.85);  // legs
    box(0.78, 0.30, 0.85, 0.85);
  } else if (shape == "disc") {
    cv::circle(img, cv::Point(n / 2, n / 2), n * 3 / 8, ink, cv::FILLED, cv::LINE_AA);
  } else {
    std::fprintf(stderr, "unknown shape '%s' (chair, table or disc)\n", shape.c_str());
    return 2;
  }
  if (!cv::imwrite(out, img)) {
    std::fprintf(stderr, "cannot write %s\n", out.c_str());
    return 1;
  }
  return 0;
}
