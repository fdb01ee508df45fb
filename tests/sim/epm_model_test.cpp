#include "ferroclimb/sim/epm_model.h"

#include <gtest/gtest.h>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

constexpr double kDt = 0.001;

/// Advances in physics-sized steps; returns the time at which `done` first held, or -1.
template <typename Done>
double advanceUntil(EpmModel* epm, double duration_s, bool on_steel, Done done) {
  const int steps = static_cast<int>(std::lround(duration_s / kDt));
  for (int i = 1; i <= steps; ++i) {
    epm->advance(kDt, on_steel);
    if (done(*epm)) return i * kDt;
  }
  return -1.0;
}

TEST(EpmModel, GivesNoForceUntilTheFirstPulseCompletes) {
  EpmModel epm;
  epm.command(MagnetCommand::kOn);
  epm.advance(0.0, true);
  EXPECT_EQ(epm.state(), MagnetState::kSwitchingOn);
  const double first_force_s =
      advanceUntil(&epm, 1.0, true, [](const EpmModel& e) { return e.forceFraction() > 0.0; });
  EXPECT_NEAR(first_force_s, 0.18, 1e-9);
  EXPECT_DOUBLE_EQ(epm.forceFraction(), 0.5);
  EXPECT_EQ(epm.pulsesFired(), 1);
  EXPECT_EQ(epm.state(), MagnetState::kSwitchingOn);
}

TEST(EpmModel, ReachesFullForceAfterTwoPulsesOnSteel) {
  EpmModel epm;
  epm.command(MagnetCommand::kOn);
  const double on_s = advanceUntil(&epm, 1.0, true,
                                   [](const EpmModel& e) { return e.state() == MagnetState::kOn; });
  EXPECT_NEAR(on_s, 2 * 0.18, 1e-9);
  EXPECT_DOUBLE_EQ(epm.forceFraction(), 1.0);
  EXPECT_EQ(epm.pulsesFired(), 2);
  EXPECT_EQ(epm.pulsesOnSteel(), 2);
}

TEST(EpmModel, PulseFiredOffTheSteelDoesNotCount) {
  EpmModel epm;
  epm.command(MagnetCommand::kOn);
  advanceUntil(&epm, 0.18, false, [](const EpmModel&) { return false; });
  EXPECT_EQ(epm.pulsesFired(), 1);
  EXPECT_EQ(epm.pulsesOnSteel(), 0);
  EXPECT_DOUBLE_EQ(epm.forceFraction(), 0.0);
  // The foot touches down during the second pulse: only that one counts.
  advanceUntil(&epm, 0.18, true, [](const EpmModel&) { return false; });
  EXPECT_EQ(epm.state(), MagnetState::kOn);
  EXPECT_EQ(epm.pulsesFired(), 2);
  EXPECT_EQ(epm.pulsesOnSteel(), 1);
  EXPECT_DOUBLE_EQ(epm.forceFraction(), 0.5);
}

TEST(EpmModel, MagnetisedInTheAirHasNoForceAndRepeatedOnDoesNotRefire) {
  EpmModel epm;
  epm.command(MagnetCommand::kOn);
  advanceUntil(&epm, 0.5, false, [](const EpmModel&) { return false; });
  EXPECT_EQ(epm.state(), MagnetState::kOn);
  EXPECT_DOUBLE_EQ(epm.forceFraction(), 0.0);
  epm.command(MagnetCommand::kOn);
  advanceUntil(&epm, 0.5, true, [](const EpmModel&) { return false; });
  EXPECT_EQ(epm.pulsesFired(), 2);
  EXPECT_DOUBLE_EQ(epm.forceFraction(), 0.0);
}

TEST(EpmModel, SwitchingOffTakes035sWithTheForceKeptUntilItCompletes) {
  EpmModel epm;
  epm.setFullyOn();
  epm.command(MagnetCommand::kOff);
  epm.advance(kDt, true);
  EXPECT_EQ(epm.state(), MagnetState::kSwitchingOff);
  EXPECT_DOUBLE_EQ(epm.forceFraction(), 1.0);
  const double off_s = kDt + advanceUntil(&epm, 1.0, true, [](const EpmModel& e) {
                         return e.state() == MagnetState::kOff;
                       });
  EXPECT_NEAR(off_s, 0.35, 1e-9);
  EXPECT_DOUBLE_EQ(epm.forceFraction(), 0.0);
  EXPECT_EQ(epm.pulsesFired(), 0);
}

TEST(EpmModel, PulseUnderWayCompletesBeforeSwitchingOff) {
  EpmModel epm;
  epm.command(MagnetCommand::kOn);
  advanceUntil(&epm, 0.1, true, [](const EpmModel&) { return false; });
  epm.command(MagnetCommand::kOff);
  advanceUntil(&epm, 0.079, true, [](const EpmModel&) { return false; });
  EXPECT_EQ(epm.state(), MagnetState::kSwitchingOn);
  advanceUntil(&epm, 0.002, true, [](const EpmModel&) { return false; });
  EXPECT_EQ(epm.state(), MagnetState::kSwitchingOff);
  EXPECT_EQ(epm.pulsesOnSteel(), 1);
  // Switched on again while switching off: the demagnetisation completes first, then a fresh cycle.
  epm.command(MagnetCommand::kOn);
  const double on_s = advanceUntil(&epm, 2.0, true,
                                   [](const EpmModel& e) { return e.state() == MagnetState::kOn; });
  EXPECT_NEAR(on_s, 0.35 - 0.001 + 2 * 0.18, 2e-3);
  EXPECT_EQ(epm.pulsesOnSteel(), 2);
}

TEST(EpmModel, KeepChangesNothing) {
  EpmModel epm;
  epm.setFullyOn();
  epm.command(MagnetCommand::kKeep);
  epm.advance(1.0, true);
  EXPECT_EQ(epm.state(), MagnetState::kOn);
  epm.setOff();
  epm.command(MagnetCommand::kKeep);
  epm.advance(1.0, true);
  EXPECT_EQ(epm.state(), MagnetState::kOff);
}

TEST(EpmModel, OneLongIntervalPassesThroughEverySwitchingEvent) {
  EpmModel epm;
  epm.command(MagnetCommand::kOn);
  epm.advance(0.5, true);
  EXPECT_EQ(epm.state(), MagnetState::kOn);
  EXPECT_EQ(epm.pulsesOnSteel(), 2);
}

TEST(EpmModel, FollowsTheConfiguredPulseCountAndTimes) {
  MagnetParams params;
  params.switch_on_s = 0.1;
  params.pulses_for_full_force = 3;
  EpmModel epm(params);
  epm.command(MagnetCommand::kOn);
  advanceUntil(&epm, 0.2, true, [](const EpmModel&) { return false; });
  EXPECT_NEAR(epm.forceFraction(), 2.0 / 3.0, 1e-12);
  EXPECT_EQ(epm.state(), MagnetState::kSwitchingOn);
  advanceUntil(&epm, 0.1, true, [](const EpmModel&) { return false; });
  EXPECT_EQ(epm.state(), MagnetState::kOn);
  EXPECT_DOUBLE_EQ(epm.forceFraction(), 1.0);
}

TEST(EpmModel, RejectsNonPositiveTimesAndPulseCounts) {
  MagnetParams params;
  params.switch_off_s = 0.0;
  EXPECT_THROW(EpmModel{params}, InputError);
  params = MagnetParams();
  params.pulses_for_full_force = 0;
  EXPECT_THROW(EpmModel{params}, InputError);
}

}  // namespace
}  // namespace ferroclimb
