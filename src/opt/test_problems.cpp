#include "src/opt/test_problems.hpp"

#include <cmath>
#include <stdexcept>

namespace pcnl::opt {

namespace {
constexpr double kPi = 3.14159265358979323846;

Problem box(int n, int m, double lo = 0.0, double hi = 1.0) {
  Problem p;
  p.variables = n;
  p.objectives = m;
  p.lower.assign(static_cast<std::size_t>(n), lo);
  p.upper.assign(static_cast<std::size_t>(n), hi);
  return p;
}
}  // namespace

Problem test_problem(const std::string& name) {
  if (name == "zdt1" || name == "zdt2" || name == "zdt3") {
    Problem p = box(30, 2);
    const int kind = name.back() - '0';
    p.evaluate = [kind](const double* x, double* f, double*) {
      double s = 0;
      for (int i = 1; i < 30; ++i) s += x[i];
      const double g = 1 + 9 * s / 29;
      const double r = x[0] / g;
      f[0] = x[0];
      f[1] = kind == 1   ? g * (1 - std::sqrt(r))
             : kind == 2 ? g * (1 - r * r)
                         : g * (1 - std::sqrt(r) - r * std::sin(10 * kPi * x[0]));
    };
    return p;
  }
  if (name == "zdt4") {
    Problem p = box(10, 2, -5.0, 5.0);
    p.lower[0] = 0.0, p.upper[0] = 1.0;
    p.evaluate = [](const double* x, double* f, double*) {
      double g = 1 + 10 * 9;
      for (int i = 1; i < 10; ++i) g += x[i] * x[i] - 10 * std::cos(4 * kPi * x[i]);
      f[0] = x[0];
      f[1] = g * (1 - std::sqrt(x[0] / g));
    };
    return p;
  }
  if (name == "zdt6") {
    Problem p = box(10, 2);
    p.evaluate = [](const double* x, double* f, double*) {
      double s = 0;
      for (int i = 1; i < 10; ++i) s += x[i];
      const double g = 1 + 9 * std::pow(s / 9, 0.25);
      f[0] = 1 - std::exp(-4 * x[0]) * std::pow(std::sin(6 * kPi * x[0]), 6);
      f[1] = g * (1 - (f[0] / g) * (f[0] / g));
    };
    return p;
  }
  if (name == "dtlz2") {
    Problem p = box(12, 3);
    p.evaluate = [](const double* x, double* f, double*) {
      double g = 0;
      for (int i = 2; i < 12; ++i) g += (x[i] - 0.5) * (x[i] - 0.5);
      const double a = x[0] * kPi / 2, b = x[1] * kPi / 2;
      f[0] = (1 + g) * std::cos(a) * std::cos(b);
      f[1] = (1 + g) * std::cos(a) * std::sin(b);
      f[2] = (1 + g) * std::sin(a);
    };
    return p;
  }
  throw std::invalid_argument("unknown problem '" + name + "'; expected zdt1, zdt2, zdt3, zdt4, zdt6 or dtlz2");
}

std::vector<double> reference_point(const std::string& name) {
  if (name == "dtlz2") return {1.0, 1.0, 1.0};
  return {1.0, 1.0};
}

}  // namespace pcnl::opt
