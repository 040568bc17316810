#include "operator/population.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

namespace vap::simop {
namespace {

// Between-subject spread, as the coefficient of variation of a log-normal
// factor on the population's average subject (OperatorParams{}). Simple
// reaction and movement times of healthy adults vary between people by
// about 15-25 % (Der & Deary 2006, reaction times across adulthood; Fitts
// slopes in MacKenzie 1992's survey); perceptual precision and learning rates
// vary more.
struct Spread {
  double time = 0.20;
  double reaction_sigma = 0.10;
  double steering = 0.15;
  double perception = 0.30;
  double learning = 0.30;
  double notice_sd = 0.12;        // additive, clamped to [0.05, 0.95]
  double yaw_select_share = 0.3;  // subjects who turn with the YAW SELECT gesture
};

double lognormal_factor(std::mt19937_64& rng, double cv) {
  const double sigma = std::sqrt(std::log(1.0 + cv * cv));
  return std::lognormal_distribution<double>(-sigma * sigma / 2.0, sigma)(rng);  // mean 1
}

OperatorParams draw_subject(std::mt19937_64& rng) {
  const Spread s;
  OperatorParams p;
  // One "speed" factor shared by the times of a subject (a fast reactor is
  // also a fast mover), and one of its own per time.
  const double speed = lognormal_factor(rng, s.time);
  p.reaction_median_s *= speed * lognormal_factor(rng, s.time / 2.0);
  p.reaction_sigma *= lognormal_factor(rng, s.reaction_sigma);
  p.fitts_a_s *= speed * lognormal_factor(rng, s.time / 2.0);
  p.fitts_b_s *= speed * lognormal_factor(rng, s.time / 2.0);
  p.dwell_s *= speed * lognormal_factor(rng, s.time / 2.0);
  p.steering_gain *= lognormal_factor(rng, s.steering);
  p.overshoot *= lognormal_factor(rng, s.steering * 2.0);
  p.position_noise_px *= lognormal_factor(rng, s.perception);
  p.angle_noise_deg *= lognormal_factor(rng, s.perception);
  p.depth_noise_m *= lognormal_factor(rng, s.perception);
  p.learning_rate *= lognormal_factor(rng, s.learning);
  p.first_trial_factor = 1.0 + (p.first_trial_factor - 1.0) * lognormal_factor(rng, s.learning);
  p.notice_probability =
      std::clamp(p.notice_probability + std::normal_distribution<double>(0.0, s.notice_sd)(rng), 0.05, 0.95);
  p.prefers_yaw_select = std::bernoulli_distribution(s.yaw_select_share)(rng);
  return p;
}

}  // namespace

std::vector<Subject> draw_population(std::uint64_t seed, int count) {
  std::mt19937_64 rng(seed);
  std::vector<Subject> subjects;
  for (int i = 1; i <= count; ++i) {
    char id[16];
    std::snprintf(id, sizeof id, "s%02d", i);
    subjects.push_back({id, draw_subject(rng)});
  }
  return subjects;
}

}  // namespace vap::simop
