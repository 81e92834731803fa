#include "tribo/monitor/circle.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace tribo::monitor {

namespace {
constexpr double kPi = 3.14159265358979323846;

double radius_about(double x, double y, double cx, double cy) { return std::hypot(x - cx, y - cy); }

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}
}  // namespace

std::optional<Circle> fit_circle(const std::vector<double>& x, const std::vector<double>& y) {
  const auto n = static_cast<Eigen::Index>(std::min(x.size(), y.size()));
  if (n < 3) return std::nullopt;
  // Centred on the points' mean, so that the normal equations do not lose the radius to the offset:
  // (x - a)^2 + (y - b)^2 = r^2  <=>  2 a x + 2 b y + (r^2 - a^2 - b^2) = x^2 + y^2, linear in a, b and the last.
  double mx = 0.0, my = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    mx += x[static_cast<std::size_t>(i)];
    my += y[static_cast<std::size_t>(i)];
  }
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
  Eigen::MatrixXd a(n, 3);
  Eigen::VectorXd b(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double u = x[static_cast<std::size_t>(i)] - mx, v = y[static_cast<std::size_t>(i)] - my;
    a(i, 0) = 2.0 * u;
    a(i, 1) = 2.0 * v;
    a(i, 2) = 1.0;
    b(i) = u * u + v * v;
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  if (qr.rank() < 3) return std::nullopt;  // on a line (or a point): no circle
  const Eigen::Vector3d s = qr.solve(b);
  const double r2 = s(2) + s(0) * s(0) + s(1) * s(1);
  if (!(r2 > 0.0) || !std::isfinite(r2)) return std::nullopt;
  Circle c{mx + s(0), my + s(1), std::sqrt(r2), 0.0};
  double ss = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double d = radius_about(x[static_cast<std::size_t>(i)], y[static_cast<std::size_t>(i)], c.cx_m, c.cy_m) - c.r_m;
    ss += d * d;
  }
  c.rms_residual_m = std::sqrt(ss / static_cast<double>(n));
  return c;
}

std::optional<std::vector<RecordRow>> rows_at_table(const std::vector<RecordRow>& rows) {
  std::vector<RecordRow> table = rows;
  for (RecordRow& r : table) {
    if (!std::isfinite(r.true_position_m)) return std::nullopt;
    r.position_m = r.true_position_m;
  }
  return table;
}

std::optional<CircleTest> circle_test(const std::vector<RecordRow>& rows, std::string& why, std::uint32_t x_axis,
                                      std::uint32_t y_axis, double polar_step_deg) {
  // One point per tick with both axes: Y's row joined to X's by the plant sample time.
  std::unordered_map<std::int64_t, std::size_t> x_at;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].axis == x_axis) x_at[rows[i].state_sample_time_ns] = i;
  }
  std::vector<double> t, xd, yd, xp, yp;
  for (const RecordRow& r : rows) {
    if (r.axis != y_axis) continue;
    const auto it = x_at.find(r.state_sample_time_ns);
    if (it == x_at.end()) continue;
    const RecordRow& rx = rows[it->second];
    const double v[] = {rx.setpoint_m, r.setpoint_m, rx.position_m, r.position_m};
    if (!std::all_of(std::begin(v), std::end(v), [](double d) { return std::isfinite(d); })) continue;
    t.push_back(r.time_s);
    xd.push_back(rx.setpoint_m);
    yd.push_back(r.setpoint_m);
    xp.push_back(rx.position_m);
    yp.push_back(r.position_m);
  }
  if (t.size() < 100) {
    why = "fewer than 100 ticks with both axes " + std::to_string(x_axis) + " and " + std::to_string(y_axis);
    return std::nullopt;
  }
  const std::optional<Circle> ref = fit_circle(xd, yd);
  if (!ref || ref->rms_residual_m > 1e-6 * ref->r_m + 1e-9) {
    why = "the setpoints of axes " + std::to_string(x_axis) + " and " + std::to_string(y_axis) + " are not a circle";
    return std::nullopt;
  }
  // The reference's angle, unwrapped: how far along the circle each tick is.
  std::vector<double> phi(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double a = std::atan2(yd[i] - ref->cy_m, xd[i] - ref->cx_m);
    if (i == 0) {
      phi[i] = a;
      continue;
    }
    double d = a - std::remainder(phi[i - 1], 2.0 * kPi);
    d = std::remainder(d, 2.0 * kPi);
    phi[i] = phi[i - 1] + d;
  }
  const double direction = phi.back() >= phi.front() ? 1.0 : -1.0;
  const double travelled = direction * (phi.back() - phi.front());
  if (travelled < 2.5 * kPi) {
    why = "the circle ran " + std::to_string(travelled * 180.0 / kPi) +
          " deg: the test needs the 90 deg lead-in and one whole revolution";
    return std::nullopt;
  }
  // The last whole revolution, starting at least 90 deg in.
  const double end_phi = phi.back();
  const double start_phi = end_phi - direction * 2.0 * kPi;
  std::size_t b = 0;
  while (b < phi.size() && direction * (phi[b] - start_phi) < 0.0) ++b;
  const std::size_t e = phi.size();

  CircleTest out;
  out.reference = *ref;
  out.revolution_start_s = t[b];
  out.revolution_end_s = t[e - 1];
  std::vector<double> err(e - b), px(xp.begin() + static_cast<std::ptrdiff_t>(b), xp.end()),
      py(yp.begin() + static_cast<std::ptrdiff_t>(b), yp.end());
  for (std::size_t i = b; i < e; ++i) err[i - b] = radius_about(xp[i], yp[i], ref->cx_m, ref->cy_m) - ref->r_m;
  out.radial_error_min_m = *std::min_element(err.begin(), err.end());
  out.radial_error_max_m = *std::max_element(err.begin(), err.end());
  out.radial_error_median_m = median(err);
  const std::optional<Circle> path = fit_circle(px, py);
  if (path) {
    out.path = *path;
    double lo = 1e300, hi = -1e300;
    for (std::size_t i = 0; i < px.size(); ++i) {
      const double r = radius_about(px[i], py[i], path->cx_m, path->cy_m);
      lo = std::min(lo, r);
      hi = std::max(hi, r);
    }
    out.circular_deviation_m = hi - lo;
  }
  // Quadrant crossings inside the revolution: the reference angle at a multiple of 90 deg.
  const double q = 0.5 * kPi;
  const double first_k = direction > 0 ? std::ceil(phi[b] / q) : std::floor(phi[b] / q);
  for (double k = first_k;; k += direction) {
    const double at = k * q;
    if (direction * (at - phi[e - 1]) > 0.0) break;
    QuadrantGlitch g;
    const long quadrant = ((static_cast<long>(std::llround(k)) % 4) + 4) % 4;
    g.angle_deg = 90.0 * static_cast<double>(quadrant);
    g.axis = quadrant % 2 == 0 ? x_axis : y_axis;  // X reverses at 0 and 180 deg, Y at 90 and 270
    auto in_window = [&](std::size_t i) {
      const double rel_deg = direction * (phi[i] - at) * 180.0 / kPi;
      return rel_deg >= -10.0 && rel_deg <= 30.0;
    };
    auto above = [&](std::size_t i) { return err[i - b] - out.radial_error_median_m; };
    double peak = 0.0;
    std::size_t at_peak = e;
    for (std::size_t i = b; i < e; ++i) {
      if (in_window(i) && std::fabs(above(i)) > std::fabs(peak)) {
        peak = above(i);
        at_peak = i;
      }
    }
    g.height_m = peak;
    if (at_peak < e && peak != 0.0) {
      // Out from the peak while the error stays on its side beyond half of it.
      auto beyond_half = [&](std::size_t i) { return in_window(i) && above(i) / peak >= 0.5; };
      std::size_t lo = at_peak, hi = at_peak;
      while (lo > b && beyond_half(lo - 1)) --lo;
      while (hi + 1 < e && beyond_half(hi + 1)) ++hi;
      g.width_deg = direction * (phi[hi] - phi[lo]) * 180.0 / kPi;
    }
    out.glitches.push_back(g);
  }
  for (const auto& g : out.glitches) {
    out.glitch_max_m = std::max(out.glitch_max_m, std::fabs(g.height_m));
    out.glitch_mean_m += std::fabs(g.height_m);
  }
  if (!out.glitches.empty()) out.glitch_mean_m /= static_cast<double>(out.glitches.size());
  // The polar plot: one point per step of angle (the tick nearest it), 0 .. 360 deg.
  if (!(polar_step_deg > 0.0 && polar_step_deg <= 90.0)) polar_step_deg = 0.5;
  std::size_t i = b;
  for (double a = 0.0; a < 360.0; a += polar_step_deg) {
    const double target = start_phi + direction * a * kPi / 180.0;
    while (i + 1 < e && direction * (phi[i + 1] - target) <= 0.0) ++i;
    const double deg = std::fmod(std::fmod(phi[i] * 180.0 / kPi, 360.0) + 360.0, 360.0);
    out.polar_angle_deg.push_back(deg);
    out.polar_error_m.push_back(err[i - b]);
  }
  return out;
}

nlohmann::json circle_json(const CircleTest& t) {
  nlohmann::json glitches = nlohmann::json::array();
  for (const auto& g : t.glitches) {
    glitches.push_back({{"angle_deg", g.angle_deg}, {"axis", g.axis}, {"height_um", 1e6 * g.height_m},
                        {"width_deg", g.width_deg}, {"width_mm", 1e3 * t.reference.r_m * g.width_deg * kPi / 180.0}});
  }
  auto circle = [](const Circle& c) {
    return nlohmann::json{{"centre_m", {c.cx_m, c.cy_m}}, {"radius_m", c.r_m}, {"rms_residual_um", 1e6 * c.rms_residual_m}};
  };
  return {{"circular_deviation_um", 1e6 * t.circular_deviation_m},
          {"radial_error_um", {{"min", 1e6 * t.radial_error_min_m},
                               {"median", 1e6 * t.radial_error_median_m},
                               {"max", 1e6 * t.radial_error_max_m}}},
          {"quadrant_glitch_um", {{"max", 1e6 * t.glitch_max_m}, {"mean", 1e6 * t.glitch_mean_m}}},
          {"glitches", glitches},
          {"reference", circle(t.reference)},
          {"path", circle(t.path)},
          {"revolution_s", {t.revolution_start_s, t.revolution_end_s}}};
}

void write_polar_csv(const std::string& path, const CircleTest& t) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write the polar plot's data");
  out << "angle_deg,radial_error_um\n";
  for (std::size_t i = 0; i < t.polar_angle_deg.size(); ++i) {
    out << t.polar_angle_deg[i] << ',' << 1e6 * t.polar_error_m[i] << "\n";
  }
}

double polar_scale_um(double worst_um) {
  if (!(worst_um > 0.0) || !std::isfinite(worst_um)) return 1.0;
  const double decade = std::pow(10.0, std::floor(std::log10(1.1 * worst_um)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * decade >= 1.1 * worst_um) return m * decade;
  }
  return 10.0 * decade;
}

std::string polar_plot(const std::string& png, const std::string& title, const std::vector<PolarTrace>& traces,
                       double limit_um) {
  static const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2",
                                  "#7f7f7f", "#bcbd22", "#17becf", "#000000", "#aec7e8"};
  const double lim = limit_um > 0.0 && std::isfinite(limit_um) ? limit_um : 1.0;
  std::ostringstream gp;
  gp << "set terminal pngcairo size 820,900 font ',9'\nset output '" << png << "'\n"
     << "set datafile separator ','\nset polar\nset angles degrees\nset size square\nset trange [0:360]\n"
     << "set rrange [" << -lim << ":" << lim << "]\nset rtics " << lim / 2.0
     << "\nset grid polar 45\nunset xtics\nunset ytics\nunset border\nset key outside below\n"
     << "set ttics 0,45 format \"%g°\"\n"
     << "set title \"" << title << "\\nradial error about the reference circle, um (the dashed circle is 0, the "
     << "centre " << -lim << ")\"\nplot 0 with lines dt 2 lc rgb '#888888' title 'reference circle'";
  for (std::size_t i = 0; i < traces.size(); ++i) {
    gp << ", \\\n     '" << traces[i].csv << "' skip 1 using 1:2 with lines lw 1.5 lc rgb '"
       << colours[i % (sizeof colours / sizeof *colours)] << "' title '" << traces[i].title << "'";
  }
  gp << "\n";
  return gp.str();
}

}  // namespace tribo::monitor
