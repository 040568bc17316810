// One simulated subject at the station, in lockstep and in one process (the
// `--fast` mode of vap-study): the simulated world, the renderer and the
// vision pipeline on its noisy frames, the station's real control loop,
// trial runner (executive, pick runner, behaviours, e-stop policy) and
// session recorder, and the simulated operator doing the manual modules
// through the joystick state and HUD clicks. Time is simulated: a 30 Hz tick
// with the physics stepped under it, the recorder's clock on the same time,
// so a session is reproducible from its seeds and runs as fast as the CPU.
//
// A Rig (study/rig.hpp): one session folder for its subject.
#pragma once

#include <cstdint>
#include <memory>

#include "operator/sim_operator.hpp"
#include "study/rig.hpp"

namespace vap::study {

class TrialRig : public Rig {
 public:
  // Throws std::runtime_error when the session cannot be opened.
  TrialRig(RigConfig config, simop::Subject subject, std::uint64_t seed);
  ~TrialRig() override;

  TrialResult run_trial(const TrialSpec& spec) override;
  void close() override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vap::study
