#pragma once
// The stages of one controller cycle, in the order AxisController::step() runs them (this is the one place the
// order is written):
//
//   sample ─> 1 estimate ─> 2 look up ─> 3 compensate ─> 4 stand-still push ─> + PD ─> 5 saturate, slew ─> u
//             c^            where, which   F^ = c^ sgn f_s    breakaway force                 |u| <= limit,
//                           direction      (learnt, bristle)   at rest                        bumpless
//
// 1. FrictionEstimator: the scheme's observer (eq. (7), (8)), or the best of its phase candidates, fed with the
//    force w the paper's way (the controller's previous command) or as the plant reports it applied; it learns only
//    where the model c sgn(v) f_s(x) holds (the presliding gate, presliding.hpp).
// 2. lookup(): where the compensation looks the friction up (x, or x + v predict_s where the force will act) and in
//    which direction (sgn(v), or at rest the reference's).
// 3. Compensator: F^ = c^ sgn(v) f_s(x) from the estimator, or the learnt table where its bin has a sample, or the
//    bristle state; faded in after a reversal.
// 4. StandstillPush: at rest off the setpoint, the breakaway force towards it; creeping, the breakaway level.
// 5. CommandShaper: u = PD + compensation, saturated to the force limit and, after a start or a retune, slewed;
//    near the envelope's speed the force along the motion tapers off (a torque-mode drive's speed limit).
//
// Each stage is built once at configuration (setup: may allocate, throws with what to fix) and runs in the cycle
// allocation-free, without locks, exceptions or virtual calls. With every option at its default the pipeline is
// the paper's method exactly: the observer fed the last command, F^ = c^ sgn(v) f_s(x) at the sampled x, no push,
// saturation at the force limit.
// Each stage's header: estimator.hpp (1), compensator.hpp (2, 3), standstill.hpp (4), shaper.hpp (5); each stage's
// configuration lists its parameters beside its members (the controller section of `tribo params`).
#include "tribo/control/compensator.hpp"
#include "tribo/control/estimator.hpp"
#include "tribo/control/shaper.hpp"
#include "tribo/control/standstill.hpp"
