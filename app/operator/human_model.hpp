// The pieces of the simulated operator's human model that are plain
// functions (docs/simulated-operator.md): the power law of practice, the
// log-normal reaction time, Fitts's law for a sub-movement's duration, and
// the inverse of the stick's deadzone that a practised operator has learnt.
#pragma once

#include <random>

#include "operator/sim_operator.hpp"

namespace vap::simop {

// Speed factor of trial `practice` (1 = the first trial) against a practised
// operator: 1 + (first_trial_factor - 1) * practice^-learning_rate, the power
// law of practice with an asymptote (Newell & Rosenbloom 1981, T = A + B N^-b).
// Multiplies every duration of the model. practice < 1 counts as 1.
double practice_factor(const OperatorParams& p, int practice);

// A reaction time: log-normal with median reaction_median_s and log-sigma
// reaction_sigma (Luce 1986, "Response Times"; Ulrich & Miller 1993), times
// `factor`.
double reaction_time_s(const OperatorParams& p, double factor, std::mt19937_64& rng);

// Duration of one aimed (sub-)movement over `distance` to a target of width
// `width` (same units): (fitts_a_s + fitts_b_s log2(2 distance / width + 1))
// times `factor` (Fitts 1954's index 2D/W, + 1 so that a movement shorter
// than the target still costs fitts_a_s; MacKenzie 1992).
double fitts_duration_s(const OperatorParams& p, double distance, double width, double factor);

// The physical deflection that a deadzone-shaped axis (teleop/axis.hpp:
// (|v| - dz) / (1 - dz)) turns into `effective` (clamped to [-1, 1]; 0 stays
// 0): what an operator who has learnt the stick's deadzone pushes.
double deflection_for(double effective, double deadzone);

// An angle in degrees wrapped to (-90, 90]: grasp lines are the same every
// half turn (the two fingers are alike).
double wrap_half_turn_deg(double deg);

}  // namespace vap::simop
