#include "sdk/uwbctl/report/paper_reference.h"

#include <array>
#include <cmath>

namespace uwb {
namespace {

// (x, y, mu cm, sigma cm), transcribed from the paper's table.
constexpr std::array<PaperPoint, 35> kPoints{{
    {2, 2, 67.66, 2.90}, {2, 3, 55.42, 2.97}, {2, 4, 65.05, 2.80}, {2, 5, 47.31, 3.51}, {2, 6, 46.07, 3.13},
    {2, 7, 54.00, 3.17}, {2, 8, 34.48, 3.30}, {3, 2, 31.74, 3.42}, {3, 3, 121.37, 4.47}, {3, 4, 23.06, 3.07},
    {3, 5, 29.34, 2.91}, {3, 6, 28.31, 2.93}, {3, 7, 22.68, 3.20}, {3, 8, 32.98, 3.73}, {4, 2, 19.75, 2.97},
    {4, 3, 21.73, 3.40}, {4, 4, 29.91, 2.90}, {4, 5, 9.27, 3.20},  {4, 6, 28.10, 2.84}, {4, 7, 35.95, 8.34},
    {4, 8, 14.88, 3.13}, {5, 2, 80.12, 3.61}, {5, 3, 61.88, 4.19}, {5, 4, 47.44, 3.57}, {5, 5, 21.28, 6.76},
    {5, 6, 31.89, 3.65}, {5, 7, 33.02, 3.72}, {5, 8, 26.27, 3.73}, {6, 2, 89.12, 2.99}, {6, 3, 99.28, 4.28},
    {6, 4, 73.01, 3.88}, {6, 5, 55.42, 6.16}, {6, 6, 10.63, 4.56}, {6, 7, 29.46, 7.01}, {6, 8, 13.00, 2.86},
}};

std::array<PaperPoint, 35> InMetres() {
  std::array<PaperPoint, 35> out = kPoints;
  for (PaperPoint& p : out) {
    p.mean_m /= 100;
    p.sigma_m /= 100;
  }
  return out;
}

}  // namespace

std::span<const PaperPoint> PaperGridPoints() {
  static const std::array<PaperPoint, 35> points = InMetres();
  return points;
}

const PaperPoint* FindPaperPoint(double x_m, double y_m, double tolerance_m) {
  for (const PaperPoint& p : PaperGridPoints()) {
    if (std::hypot(p.x_m - x_m, p.y_m - y_m) <= tolerance_m) return &p;
  }
  return nullptr;
}

double PaperMeanOfMeansM() {
  double sum = 0;
  for (const PaperPoint& p : PaperGridPoints()) sum += p.mean_m;
  return sum / double(PaperGridPoints().size());
}

}  // namespace uwb
