#include "tribo/common/profile.hpp"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace tribo {

FrictionProfile::FrictionProfile(double period_m, double origin_m, std::vector<double> values_n)
    : period_m_(period_m), origin_m_(origin_m), values_n_(std::move(values_n)) {
  if (!(std::isfinite(period_m_) && period_m_ > 0.0)) {
    throw std::invalid_argument("friction profile: period_m must be a positive finite length, got " +
                                std::to_string(period_m_));
  }
  if (!std::isfinite(origin_m_)) throw std::invalid_argument("friction profile: origin_m must be finite");
  if (values_n_.empty()) throw std::invalid_argument("friction profile: needs at least one segment");
  for (std::size_t i = 0; i < values_n_.size(); ++i) {
    if (!(std::isfinite(values_n_[i]) && values_n_[i] > 0.0)) {
      throw std::invalid_argument("friction profile: segment " + std::to_string(i) +
                                  " must be a positive finite force in N, got " + std::to_string(values_n_[i]));
    }
  }
  segment_m_ = period_m_ / static_cast<double>(values_n_.size());
}

std::int64_t FrictionProfile::segment_index(double x_m) const noexcept {
  return static_cast<std::int64_t>(std::floor((x_m - origin_m_) / segment_m_));
}

double FrictionProfile::value_of_segment(std::int64_t index) const noexcept {
  const auto n = static_cast<std::int64_t>(values_n_.size());
  std::int64_t i = index % n;
  if (i < 0) i += n;
  return values_n_[static_cast<std::size_t>(i)];
}

double FrictionProfile::mean_n() const noexcept {
  if (values_n_.empty()) return 0.0;
  return std::accumulate(values_n_.begin(), values_n_.end(), 0.0) / static_cast<double>(values_n_.size());
}

namespace {
std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_commas(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) cells.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

double parse_number(const std::string& cell, const std::string& where, const char* what) {
  std::size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(cell, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != cell.size()) {
    throw std::invalid_argument(where + ": " + what + " is not a number: '" + cell + "'");
  }
  if (!std::isfinite(value)) throw std::invalid_argument(where + ": " + what + " must be finite, got '" + cell + "'");
  return value;
}
}  // namespace

ProfileSet paper_profile(std::uint64_t seed, int segments, double period_m, double min_n, double max_n) {
  if (segments < 1) throw std::invalid_argument("paper profile: segments must be >= 1");
  if (!(min_n > 0.0 && max_n >= min_n)) throw std::invalid_argument("paper profile: need 0 < min_n <= max_n");
  std::uint64_t state = seed;
  std::vector<double> values(static_cast<std::size_t>(segments));
  for (auto& v : values) {
    const double u = static_cast<double>(splitmix64(state) >> 11) * 0x1.0p-53;  // uniform in [0, 1)
    v = min_n + (max_n - min_n) * u;
  }
  return ProfileSet::symmetric(FrictionProfile(period_m, 0.0, std::move(values)));
}

ProfileSet ballscrew_profile(const BallscrewProfileSpec& spec) {
  if (spec.segments < 1) throw std::invalid_argument("ballscrew profile: segments must be >= 1");
  if (!(spec.pitch_m > 0.0)) throw std::invalid_argument("ballscrew profile: pitch must be > 0");
  if (!(spec.forward_n > 0.0 && spec.backward_n > 0.0)) throw std::invalid_argument("ballscrew profile: levels must be > 0");
  // Harmonic h has relative amplitude ripple / 2^(h-1); their sum stays below 2 ripple, so ripple < 0.5 keeps
  // f_s positive.
  if (!(spec.ripple >= 0.0 && spec.ripple < 0.5)) throw std::invalid_argument("ballscrew profile: ripple must be in [0, 0.5)");
  if (spec.harmonics < 1 || spec.harmonics > 16) throw std::invalid_argument("ballscrew profile: harmonics must be 1..16");
  std::uint64_t state = spec.seed;
  auto uniform = [&state] { return static_cast<double>(splitmix64(state) >> 11) * 0x1.0p-53; };
  std::vector<double> phase_fwd(static_cast<std::size_t>(spec.harmonics)), phase_bwd(phase_fwd.size());
  for (std::size_t h = 0; h < phase_fwd.size(); ++h) {
    phase_fwd[h] = 2.0 * M_PI * uniform();
    // The same balls and grooves in both directions: the fundamental keeps its phase (shifted a little), the
    // higher harmonics differ.
    phase_bwd[h] = h == 0 ? phase_fwd[h] + 0.3 : 2.0 * M_PI * uniform();
  }
  const double seg = spec.pitch_m / spec.segments;
  // Each segment holds the mean of the smooth profile over it (the integral of each cosine in closed form).
  auto mean_over = [&](double level, const std::vector<double>& phases, int i) {
    double sum = 1.0;
    for (std::size_t h = 0; h < phases.size(); ++h) {
      const double w = 2.0 * M_PI * static_cast<double>(h + 1) / spec.pitch_m;
      const double a = spec.ripple / std::ldexp(1.0, static_cast<int>(h));
      const double x0 = i * seg, x1 = (i + 1) * seg;
      sum += a * (std::sin(w * x1 + phases[h]) - std::sin(w * x0 + phases[h])) / (w * seg);
    }
    return level * sum;
  };
  std::vector<double> fwd(static_cast<std::size_t>(spec.segments)), bwd(fwd.size());
  for (int i = 0; i < spec.segments; ++i) {
    fwd[static_cast<std::size_t>(i)] = mean_over(spec.forward_n, phase_fwd, i);
    bwd[static_cast<std::size_t>(i)] = mean_over(spec.backward_n, phase_bwd, i);
  }
  return ProfileSet{FrictionProfile(spec.pitch_m, 0.0, std::move(fwd)), FrictionProfile(spec.pitch_m, 0.0, std::move(bwd)),
                    true};
}

ProfileSet parse_profile_csv(std::istream& in, const std::string& source_name) {
  double header_period = std::nan("");
  bool have_columns = false;
  bool with_backward = false;
  std::vector<double> xs, forward, backward;
  std::vector<int> row_lines;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string where = source_name + ":" + std::to_string(line_no);
    const std::string t = trim(line);
    if (t.empty()) continue;
    if (t[0] == '#') {
      const auto colon = t.find(':');
      if (colon != std::string::npos && trim(t.substr(1, colon - 1)) == "period_m") {
        header_period = parse_number(trim(t.substr(colon + 1)), where, "period_m");
        if (header_period <= 0.0) throw std::invalid_argument(where + ": period_m must be positive");
      }
      continue;
    }
    const auto cells = split_commas(t);
    if (!have_columns) {
      if (cells.size() < 2 || cells.size() > 3 || cells[0] != "x_m" || cells[1] != "forward_n" ||
          (cells.size() == 3 && cells[2] != "backward_n")) {
        throw std::invalid_argument(where + ": expected the column header 'x_m,forward_n' or "
                                    "'x_m,forward_n,backward_n', got '" + t + "'");
      }
      with_backward = cells.size() == 3;
      have_columns = true;
      continue;
    }
    const std::size_t want = with_backward ? 3 : 2;
    if (cells.size() != want) {
      throw std::invalid_argument(where + ": expected " + std::to_string(want) + " columns, got " +
                                  std::to_string(cells.size()));
    }
    xs.push_back(parse_number(cells[0], where, "x_m"));
    const double f = parse_number(cells[1], where, "forward_n");
    if (f <= 0.0) throw std::invalid_argument(where + ": forward_n must be a positive force in N, got " + cells[1]);
    forward.push_back(f);
    if (with_backward) {
      const double b = parse_number(cells[2], where, "backward_n");
      if (b <= 0.0) throw std::invalid_argument(where + ": backward_n must be a positive force in N, got " + cells[2]);
      backward.push_back(b);
    }
    row_lines.push_back(line_no);
  }
  if (!have_columns) throw std::invalid_argument(source_name + ": no column header 'x_m,forward_n[,backward_n]'");
  if (xs.empty()) throw std::invalid_argument(source_name + ": no segment rows");

  double spacing = std::nan("");
  if (xs.size() >= 2) {
    spacing = xs[1] - xs[0];
    if (!(spacing > 0.0)) {
      throw std::invalid_argument(source_name + ":" + std::to_string(row_lines[1]) +
                                  ": x_m must increase from row to row");
    }
  } else if (std::isfinite(header_period)) {
    spacing = header_period;
  } else {
    throw std::invalid_argument(source_name + ": a single-segment profile needs a '# period_m: ...' header");
  }
  const double tolerance = 1e-6 * spacing;
  for (std::size_t i = 1; i < xs.size(); ++i) {
    const double expected = xs[0] + static_cast<double>(i) * spacing;
    if (std::fabs(xs[i] - expected) > tolerance) {
      throw std::invalid_argument(source_name + ":" + std::to_string(row_lines[i]) + ": x_m = " +
                                  std::to_string(xs[i]) + " breaks the even spacing of " + std::to_string(spacing) +
                                  " m (expected " + std::to_string(expected) + ")");
    }
  }
  const double span = spacing * static_cast<double>(xs.size());
  if (std::isfinite(header_period) && std::fabs(span - header_period) > 1e-6 * header_period) {
    throw std::invalid_argument(source_name + ":" + std::to_string(row_lines.back()) + ": " +
                                std::to_string(xs.size()) + " rows spaced " + std::to_string(spacing) +
                                " m span " + std::to_string(span) + " m, but the header says period_m: " +
                                std::to_string(header_period));
  }
  const double period = std::isfinite(header_period) ? header_period : span;
  FrictionProfile fwd(period, xs[0], forward);
  if (!with_backward) return ProfileSet::symmetric(fwd);
  return ProfileSet{fwd, FrictionProfile(period, xs[0], backward), true};
}

ProfileSet load_profile_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot open profile file '" + path + "'");
  return parse_profile_csv(in, path);
}

void write_profile_csv(std::ostream& out, const ProfileSet& profiles) {
  const auto& f = profiles.forward;
  out << "# tribo friction profile\n# period_m: " << std::setprecision(17) << f.period_m() << "\n";
  out << (profiles.asymmetric ? "x_m,forward_n,backward_n\n" : "x_m,forward_n\n");
  for (std::size_t i = 0; i < f.values_n().size(); ++i) {
    out << f.segment_start_m(static_cast<std::int64_t>(i)) << ',' << f.values_n()[i];
    if (profiles.asymmetric) out << ',' << profiles.backward.values_n()[i];
    out << '\n';
  }
}

}  // namespace tribo
