#include "report_parts.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace tribo::monitor {
namespace fs = std::filesystem;
using nlohmann::json;

// Each segment is drawn as a step and again as a horizontal bar of its length, so the last one shows too.
std::string profile_plot(const RunInfo& info) {
  const bool has_true = info.has_true_profile, has_model = info.has_model_profile;
  const bool asymmetric = has_true && info.true_profile.asymmetric;
  auto bars = [](const char* file, int column, const ProfileSet& p, const char* style) {
    std::ostringstream s;
    s << "'" << file << "' using 1:" << column << ":(" << p.forward.segment_m() << "):(0) with vectors nohead "
      << style << " notitle";
    return s.str();
  };
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1000,420 font ',10'\nset output 'fig5_profile.png'\n"
        "set datafile separator ','\nset title 'Friction profile f_s(x) (paper, Figure 5)'\n"
        "set xlabel 'position x (m)'\nset ylabel 'f_s (N)'\nset grid\nset key outside right\n"
        "plot ";
  std::vector<std::string> parts;
  if (has_true) {
    parts.push_back("'profile_true.csv' using 1:2 with steps lw 2 lc rgb '#1f77b4' title 'true, forward'");
    parts.push_back(bars("profile_true.csv", 2, info.true_profile, "lw 2 lc rgb '#1f77b4'"));
    if (asymmetric) {
      parts.push_back("'profile_true.csv' using 1:3 with steps lw 1 lc rgb '#17becf' title 'true, backward'");
      parts.push_back(bars("profile_true.csv", 3, info.true_profile, "lw 1 lc rgb '#17becf'"));
    }
  }
  if (has_model) {
    parts.push_back("'profile_model.csv' using 1:2 with steps dt 2 lw 1.5 lc rgb '#d62728' title 'model, forward'");
    parts.push_back(bars("profile_model.csv", 2, info.model_profile, "dt 2 lw 1.5 lc rgb '#d62728'"));
  }
  for (std::size_t i = 0; i < parts.size(); ++i) gp << (i ? ", \\\n     " : "") << parts[i];
  gp << "\n";
  return gp.str();
}

// Figures 6 and 7 of the paper: position vs reference above, true vs estimated friction below (axis 0).
std::string response_plot(const std::string& scheme, std::size_t first_row, std::size_t last_row,
                          std::size_t index) {
  std::ostringstream gp;
  const std::string range = "every ::" + std::to_string(first_row) + "::" + std::to_string(last_row);
  auto col = [](const char* name) { return "$" + std::to_string(record_column(name)); };
  auto series = [&](const char* y) {
    return " using " + std::to_string(record_column("time_s")) + ":(" + col("axis") + " == 0 ? " + col(y) + " : NaN)";
  };
  gp << "set terminal pngcairo size 1000,700 font ',10'\nset output 'response_" << index << "_" << scheme
     << ".png'\nset datafile separator ','\nunset title\nset multiplot layout 2,1 title 'scheme: " << scheme
     << " (axis 0)'\nset grid\nset key outside right\nset xlabel 'time (s)'\n"
     << "set ylabel 'position (m)'\n"
     << "plot 'record.csv' skip 1 " << range << series("setpoint_m")
     << " with lines dt 4 lc rgb '#444444' title 'reference', \\\n"
     << "     '' skip 1 " << range << series("position_m") << " with lines lw 1.5 lc rgb '#1f77b4' title 'position'\n"
     << "set ylabel 'friction (N)'\n"
     << "plot 'record.csv' skip 1 " << range << series("true_friction_n")
     << " with lines lc rgb '#444444' title 'true', \\\n"
     << "     '' skip 1 " << range << series("friction_estimate_n")
     << " with lines lc rgb '#d62728' title 'estimated'\n"
     << "unset multiplot\n";
  return gp.str();
}

// Latency histograms with log-scale counts (as LinuxCNC's latency-histogram draws them): 2 us bins up to 2 ms,
// one overflow bin beyond. Writes timing_histogram.csv and returns the script that plots it.
std::string timing_histogram(const fs::path& dir, const std::vector<RecordRow>& rows) {
  constexpr double kBinUs = 2.0;
  constexpr std::size_t kBins = 1001;
  const auto& measures = timing_measures();
  std::vector<std::vector<std::uint64_t>> counts(measures.size(), std::vector<std::uint64_t>(kBins, 0));
  for (const auto& r : rows) {
    for (std::size_t m = 0; m < measures.size(); ++m) {
      const double v = measures[m].us(r);
      if (!(v >= 0.0)) continue;
      ++counts[m][std::min(kBins - 1, static_cast<std::size_t>(v / kBinUs))];
    }
  }
  std::ofstream out(dir / "timing_histogram.csv");
  out << "bin_start_us";
  for (const auto& m : measures) out << ',' << m.name;
  out << "\n";
  for (std::size_t b = 0; b < kBins; ++b) {
    out << static_cast<double>(b) * kBinUs;
    for (std::size_t m = 0; m < measures.size(); ++m) out << ',' << counts[m][b];
    out << "\n";
  }
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1000," << 200 * measures.size() << " font ',9'\nset output 'timing_histograms.png'\n"
        "set datafile separator ','\nset multiplot layout " << measures.size()
     << ",1 title 'Loop timing: counts per 2 us bin, log scale (last bin: 2 ms and more)'\n"
        "set logscale y\nset yrange [0.8:*]\nset xrange [0:*]\nset ylabel 'count'\nset grid\nset key top right\n";
  for (std::size_t m = 0; m < measures.size(); ++m) {
    if (m + 1 == measures.size()) gp << "set xlabel 'us'\n";
    gp << "plot 'timing_histogram.csv' skip 1 using 1:($" << m + 2 << " > 0 ? $" << m + 2
       << " : NaN) with impulses lw 2 title '" << measures[m].title << "'\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}


bool have_gnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

void run_gnuplot(const std::string& dir, const std::string& script_name, const std::string& script, json& warnings) {
  const fs::path script_path = fs::path(dir) / script_name;
  {
    std::ofstream(script_path, std::ios::app) << script << "\n";
  }
  FILE* gp = popen(("cd '" + dir + "' && gnuplot 2>&1").c_str(), "w");
  if (gp == nullptr) {
    warnings.push_back("cannot start gnuplot");
    return;
  }
  std::fputs(script.c_str(), gp);
  if (pclose(gp) != 0) warnings.push_back("gnuplot failed; see " + script_path.string());
}

}  // namespace tribo::monitor
