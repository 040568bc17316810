#include "operator/human_model.hpp"

#include <algorithm>
#include <cmath>

namespace vap::simop {

double practice_factor(const OperatorParams& p, int practice) {
  const double n = std::max(1, practice);
  return 1.0 + (p.first_trial_factor - 1.0) * std::pow(n, -p.learning_rate);
}

double reaction_time_s(const OperatorParams& p, double factor, std::mt19937_64& rng) {
  std::lognormal_distribution<double> rt(std::log(p.reaction_median_s), p.reaction_sigma);
  return rt(rng) * factor;
}

double fitts_duration_s(const OperatorParams& p, double distance, double width, double factor) {
  const double w = std::max(width, 1e-9);
  return (p.fitts_a_s + p.fitts_b_s * std::log2(2.0 * std::abs(distance) / w + 1.0)) * factor;
}

double deflection_for(double effective, double deadzone) {
  const double e = std::clamp(effective, -1.0, 1.0);
  if (e == 0.0) return 0.0;
  return std::copysign(deadzone + (1.0 - deadzone) * std::abs(e), e);
}

double wrap_half_turn_deg(double deg) {
  double a = std::fmod(deg, 180.0);
  if (a <= -90.0) a += 180.0;
  if (a > 90.0) a -= 180.0;
  return a;
}

}  // namespace vap::simop
