#include "tools/calibrate_output.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace tribo::calibrate_tool {

void write_breakaway_rows(std::ofstream& csv, const calibrate::BreakawayScan& scan, std::size_t& written,
                          std::size_t upto) {
  for (; written < upto; ++written) {
    const calibrate::Breakaway& b = scan.measurements()[written];
    csv << b.position << ',' << b.direction << ',' << b.repeat << ',' << b.x_m << ',' << b.force_n << ',' << b.t_s
        << ',' << b.presliding_m << ',' << b.contact_m << ',' << b.ramp_n_per_s << '\n';
  }
  csv.flush();
}

Spread worst_spread(const calibrate::BreakawayScan& scan, int positions) {
  double worst[2] = {0.0, 0.0};  // backward, forward
  for (int pos = 0; pos < positions; ++pos) {
    for (int d = 0; d < 2; ++d) {
      double s = 0, s2 = 0;
      int n = 0;
      for (std::size_t i = 0; i < scan.count(); ++i) {
        const auto& b = scan.measurements()[i];
        if (b.position != pos || (b.direction > 0) != (d == 1)) continue;
        if (b.ramp_n_per_s != scan.config().ramp_n_per_s) continue;  // a rate check, slower on purpose
        s += std::fabs(b.force_n);
        s2 += b.force_n * b.force_n;
        ++n;
      }
      if (n > 1) worst[d] = std::max(worst[d], std::sqrt(std::max(0.0, (s2 - s * s / n) / (n - 1))));
    }
  }
  return Spread{worst[1], worst[0]};
}

void write_true_breakaway(const std::string& path, const ProfileSet& measured, const ProfileSet& truth, double scale) {
  std::ofstream t(path);
  t << "x_m,forward_n,backward_n\n";
  for (int j = 0; j < 1000; ++j) {
    const double x = measured.forward.origin_m() + (j + 0.5) * measured.forward.period_m() / 1000;
    t << x << ',' << scale * truth.forward.at(x) << ',' << scale * truth.backward.at(x) << '\n';
  }
}

std::string profile_plot(bool with_truth) {
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1000,700\nset output 'calibration.png'\nset datafile separator ','\n"
        "set multiplot layout 2,1 title 'Breakaway friction against position (paper, Figure 4)'\n"
        "set grid\nset ylabel 'N'\n";
  for (int d = 0; d < 2; ++d) {
    const char* name = d == 0 ? "forward (+x)" : "backward (-x)";
    const int col = d == 0 ? 2 : 3;
    if (d == 1) gp << "set xlabel 'position, mm'\n";
    gp << "plot 'breakaway.csv' skip 1 using ($2 " << (d == 0 ? ">" : "<") << " 0 ? $4*1e3 : NaN):(abs($5)) "
       << "with points pt 7 ps 0.5 title '" << name << ": each ramp'";
    gp << ", 'profile.csv' using ($1*1e3):" << col << " with steps lw 2 title 'measured profile'";
    if (with_truth) gp << ", 'profile_true_breakaway.csv' using ($1*1e3):" << col << " with lines title 'true'";
    gp << "\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

std::string pitch_plot() {
  return "set datafile separator ','\nset grid\nset terminal pngcairo size 1000,500\n"
         "set output 'fig2_velocity_time.png'\nset title 'Velocity at constant voltage against time (paper, Figure 2)'\n"
         "set xlabel 's'\nset ylabel 'mm/s'\n"
         "plot 'pitch_runs.csv' skip 1 using ($2 > 0 ? $3 : NaN):($5*1e3) with lines title 'forward', "
         "'' skip 1 using ($2 < 0 ? $3 : NaN):($5*1e3) with lines title 'backward'\n"
         "set output 'fig3_velocity_position.png'\n"
         "set title 'Velocity against position (paper, Figure 3): the pattern repeats with the screw pitch'\n"
         "set xlabel 'position, mm'\n"
         "plot 'pitch_runs.csv' skip 1 using ($2 > 0 ? $4*1e3 : NaN):($5*1e3) with lines title 'forward', "
         "'' skip 1 using ($2 < 0 ? $4*1e3 : NaN):(-$5*1e3) with lines title 'backward (speed)'\n";
}

}  // namespace tribo::calibrate_tool
