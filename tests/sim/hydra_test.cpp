// The simulated HyDrA head (thesis Chapter 7): projection and joint
// kinematics against hand-computed points, configurations and their sizes,
// delays that shift signals by exactly their length, tracking loss, joint
// limits, determinism, and a short learning run that can fail.
#include "wirefit/sim/hydra.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "wirefit/sim/controllers.hpp"

namespace wirefit::sim {
namespace {

HydraOptions quiet() {
  HydraOptions o;
  o.pixel_noise = 0.0;
  return o;
}

double focal_px(const HydraOptions& o) { return (o.width / 2.0) / std::tan(o.hfov / 2.0); }

TEST(HydraCamera, ProjectsHandComputedPoints) {
  const HydraOptions o = quiet();
  const double f = focal_px(o), y_right = -o.baseline / 2;
  // Joints at zero: the right camera looks along +x from (0, -b/2, 0).
  auto p = HydraPlant::project(o, {0, 0, 0, 0}, 1, {1.0, y_right, 0.0});
  ASSERT_TRUE(p);
  EXPECT_NEAR((*p)[0], 0.0, 1e-9);
  EXPECT_NEAR((*p)[1], 0.0, 1e-9);
  // 0.1 m to the left at 1 m appears 0.1 f pixels left of centre (x negative).
  p = HydraPlant::project(o, {0, 0, 0, 0}, 1, {1.0, y_right + 0.1, 0.0});
  EXPECT_NEAR((*p)[0], -0.1 * f, 1e-9);
  // 0.05 m up appears 0.05 f pixels above centre (y negative).
  p = HydraPlant::project(o, {0, 0, 0, 0}, 1, {1.0, y_right, 0.05});
  EXPECT_NEAR((*p)[1], -0.05 * f, 1e-9);
  // The right verge turned left by atan(0.1 / 1) centres the head's midline point at 1 m.
  p = HydraPlant::project(o, {0, 0, 0, std::atan(0.1)}, 1, {1.0, 0.0, 0.0});
  EXPECT_NEAR((*p)[0], 0.0, 1e-9);
  // Tilt (common elevation) up by 0.1 rad centres a point raised by tan(0.1) at 1 m, in either camera.
  for (int camera : {0, 1}) {
    const double y0 = camera == 0 ? o.baseline / 2 : y_right;
    p = HydraPlant::project(o, {0, 0.1, 0, 0}, camera, {1.0, y0, std::tan(0.1)});
    EXPECT_NEAR((*p)[0], 0.0, 1e-9);
    EXPECT_NEAR((*p)[1], 0.0, 1e-9);
  }
  // Pan turns the whole head: the cameras' verge axes move with it (Helmholtz: pan, tilt, then verge).
  const double pan = 0.3;
  const std::array<double, 3> ahead{std::cos(pan) * 2.0 + std::sin(pan) * 0.1, std::sin(pan) * 2.0 - std::cos(pan) * 0.1, 0.0};
  p = HydraPlant::project(o, {pan, 0, 0, 0}, 1, ahead);
  EXPECT_NEAR((*p)[0], 0.0, 1e-9);
  EXPECT_NEAR((*p)[1], 0.0, 1e-9);
  // Behind the camera: nothing.
  EXPECT_FALSE(HydraPlant::project(o, {0, 0, 0, 0}, 1, {-1.0, 0.0, 0.0}));
  // Parallax: the optical centre ahead of the verge axis changes where a near point appears once the camera turns.
  HydraOptions offset = o;
  offset.parallax = 0.03;
  const auto with = HydraPlant::project(offset, {0, 0, 0, 0.2}, 1, {0.5, y_right, 0.0});
  const auto without = HydraPlant::project(o, {0, 0, 0, 0.2}, 1, {0.5, y_right, 0.0});
  EXPECT_GT(std::abs((*with)[0] - (*without)[0]), 1.0);
}

TEST(HydraConfig, ConfigurationsHaveTheDocumentedSizes) {
  HydraConfig c;
  EXPECT_EQ(HydraConfig::parse("right-verge/right-x", c), "");
  EXPECT_EQ(c.state_size(), 4);  // Fig 7.6: 2 per joint, 2 per axis
  EXPECT_EQ(c.action_size(), 1);
  EXPECT_EQ(HydraConfig::parse("all/all", c), "");
  EXPECT_EQ(c.state_size(), 16);
  EXPECT_EQ(c.action_size(), 4);
  EXPECT_EQ(c.name(), "pan,tilt,left-verge,right-verge/left-x,left-y,right-x,right-y");
  EXPECT_EQ(HydraConfig::parse("p,t/none", c), "");
  EXPECT_EQ(c.state_size(), 4);
  EXPECT_EQ(c.action_size(), 2);
  EXPECT_EQ(c.name(), "pan,tilt/none");
  EXPECT_EQ(HydraConfig::parse("lv,rv/lx,rx", c), "");
  EXPECT_EQ(c.state_size(), 8);
  HydraOptions o = quiet();
  o.config = c;
  HydraPlant plant(o);
  EXPECT_EQ(plant.state_size(), 8);
  EXPECT_EQ(plant.action_size(), 2);
  EXPECT_EQ(plant.state().size(), 8u);
}

TEST(HydraConfig, MalformedConfigurationsAreRefusedWithTheReason) {
  HydraConfig c;
  const HydraConfig before = c;
  EXPECT_EQ(HydraConfig::parse("right-verge", c), "--hydra-config 'right-verge' must be JOINTS/AXES, e.g. right-verge/right-x or all/all");
  EXPECT_EQ(HydraConfig::parse("neck/rx", c),
            "--hydra-config: unknown joint 'neck' (pan, tilt, left-verge or lv, right-verge or rv, all)");
  EXPECT_EQ(HydraConfig::parse("rv/zz", c),
            "--hydra-config: unknown image axis 'zz' (left-x or lx, left-y or ly, right-x or rx, right-y or ry, all, none)");
  EXPECT_EQ(HydraConfig::parse("rv,rv/rx", c), "--hydra-config: 'rv' is named twice");
  EXPECT_EQ(HydraConfig::parse("none/rx", c),
            "--hydra-config: unknown joint 'none' (pan, tilt, left-verge or lv, right-verge or rv, all)");
  EXPECT_EQ(HydraConfig::parse("/rx", c), "--hydra-config: at least one joint is needed (the joints are the actions)");
  EXPECT_NE(HydraConfig::parse("rv/rx/ry", c).find("must be JOINTS/AXES"), std::string::npos);
  EXPECT_EQ(c.joints, before.joints);  // a refused string changes nothing
  EXPECT_EQ(c.axes, before.axes);
  HydraTarget t = HydraTarget::swing;
  EXPECT_FALSE(parse_hydra_target("bouncing", t));
  EXPECT_EQ(t, HydraTarget::swing);
  EXPECT_TRUE(parse_hydra_target("apparatus-static", t));
  EXPECT_EQ(t, HydraTarget::apparatus_static);
}

TEST(HydraJoints, CommandsArriveAfterTheActuationDelayAndFollowTheAccelerationLimit) {
  for (const int actuation : {0, 1}) {
    HydraOptions o = quiet();
    o.actuation_frames = actuation;
    HydraPlant plant(o);
    const double start = plant.joints()[3], dt = o.frame_period, a = o.max_acceleration[3];
    const std::vector<double> full{1.0};
    plant.step(full);
    // Frames after the command arrives: the velocity rises by a dt per frame, up to the joint's speed.
    double expected = 0.0, v = 0.0;
    for (int f = actuation; f < o.frames_per_action; ++f) v = std::min(v + a * dt, o.max_velocity[3]), expected += v * dt;
    EXPECT_NEAR(plant.joints()[3] - start, expected, 1e-12) << actuation;
    EXPECT_EQ(plant.state()[1], 1.0);  // the reported velocity is the last command (7.4.1)
  }
}

TEST(HydraJoints, AJointSlowsNearItsLimitAndStopsThere) {
  HydraPlant plant(quiet());
  const std::vector<double> full{1.0};
  for (int i = 0; i < 60; ++i) plant.step(full);
  EXPECT_LE(plant.joints()[3], plant.options().limit[3] + 1e-12);
  EXPECT_GT(plant.joints()[3], plant.options().limit[3] - plant.options().limit_margin);
  EXPECT_LT(std::abs(plant.joint_velocities()[3]), 0.2);  // slowed to (nearly) rest, not at full speed
}

// The camera two actions late, the joint encoders not late: each component
// of the delayed state is the plant's own at its sensor's delay.
TEST(HydraDelays, TheCameraLagsByExactlyItsDelayAndTheEncodersDoNot) {
  HydraOptions o = quiet();
  o.target = HydraTarget::swing;
  HydraPlant plant(o), reference(o);
  DelayedPlant delayed(plant, hydra_delays(o.config, 2));
  delayed.reset(9);
  reference.reset(9);
  std::vector<std::vector<double>> history;
  StepResult r;
  for (int t = 0; t < 12; ++t) {
    const std::vector<double> u{0.3 * std::sin(0.5 * t)};
    history.emplace_back(reference.state().begin(), reference.state().end());
    reference.step(u);
    delayed.step(u, std::span<StepResult>(&r, 1));
    const auto s = delayed.state(0);
    ASSERT_EQ(s.size(), 4u);  // no pending commands appended: the velocity is the last command already
    EXPECT_EQ(s[0], reference.state()[0]) << t;  // joint angle: now
    EXPECT_EQ(s[1], reference.state()[1]) << t;  // joint velocity: now
    if (t >= 2) {
      EXPECT_EQ(s[2], history[static_cast<std::size_t>(t - 1)][2]) << t;  // image error: two actions old
      EXPECT_EQ(s[3], history[static_cast<std::size_t>(t - 1)][3]) << t;
    }
  }
}

TEST(HydraTracking, ACoveredTargetMakesTheStateInvalidAndTheTransitionIrrelevant) {
  HydraOptions o = quiet();
  o.target = HydraTarget::static_steps;
  HydraPlant plant(o);
  ASSERT_TRUE(plant.state_valid());
  const std::vector<double> still{0.0};
  bool covered = false;
  for (int i = 0; i < 100 && !covered; ++i) {
    const StepResult r = plant.step(still);
    if (plant.scene().covered) {
      covered = true;
      EXPECT_FALSE(plant.state_valid());
      EXPECT_TRUE(r.irrelevant);  // not learned across (5.1)
    }
  }
  ASSERT_TRUE(covered);
  for (int i = 0; i < 10; ++i) plant.step(still);  // revealed somewhere in view
  EXPECT_TRUE(plant.state_valid());
  EXPECT_EQ(plant.targets_shown(), 2u);
}

TEST(HydraTracking, AStillHeadLosesAFastTargetToMotionBlur) {
  HydraOptions o = quiet();
  o.target = HydraTarget::swing;
  o.blur_speed = 100.0;  // a tracker that cannot follow much
  HydraPlant plant(o);
  const std::vector<double> still{0.0};
  for (int i = 0; i < 60; ++i) plant.step(still);
  EXPECT_GT(plant.blur_losses(), 0u);
}

TEST(HydraReward, Fig76AbsoluteValuesByHand) {
  HydraOptions o = quiet();
  o.target = HydraTarget::static_steps;
  HydraPlant plant(o);
  const std::vector<double> u{0.4};
  const StepResult r = plant.step(u);
  ASSERT_TRUE(plant.state_valid());
  const auto s = plant.state();
  EXPECT_NEAR(r.reward, -std::abs(s[2]) - o.velocity_weight * std::abs(s[3]) - o.smooth_weight * 0.4, 1e-12);
}

TEST(HydraPlant, TheSameSeedGivesTheSameRun) {
  HydraOptions o = quiet();
  o.pixel_noise = 0.5;
  o.target = HydraTarget::apparatus;
  HydraPlant a(o), b(o), c(o);
  a.reset(4);
  b.reset(4);
  c.reset(5);
  bool differs = false;
  for (int i = 0; i < 300; ++i) {
    const std::vector<double> u{0.5 * std::sin(0.1 * i)};
    const StepResult ra = a.step(u), rb = b.step(u);
    c.step(u);
    ASSERT_EQ(std::vector<double>(a.state().begin(), a.state().end()),
              std::vector<double>(b.state().begin(), b.state().end()));
    ASSERT_EQ(ra.reward, rb.reward);
    differs = differs || a.scene().position != c.scene().position;
  }
  EXPECT_TRUE(differs);
}

TEST(HydraBaseline, ThePdControllerFixatesStaticTargets) {
  HydraProtocol p;
  p.plant = quiet();
  p.train_actions = 0;
  p.evaluate_seconds = 30.0;
  p.delays = hydra_delays(p.plant.config, 1);
  HydraBaseline pd(p.plant);
  const RunResult r = run_hydra_protocol(pd, p, 2);
  double settled = 0.0, steady = 100.0;
  for (const auto& [n, v] : r.metrics) {
    if (n == "static_settled_fraction") settled = v;
    if (n == "static_steady_px") steady = v;
  }
  EXPECT_GE(settled, 0.8);
  EXPECT_LT(steady, 3.0);
}

// A short run from scratch on static targets: the learned controller keeps
// the target nearer the centre than random commands do.
TEST(HydraLearning, StaticTrainingBeatsRandom) {
  HydraProtocol p;
  p.train_actions = 1500;
  p.evaluate_seconds = 20.0;
  p.delays = hydra_delays(p.plant.config, 1);
  LearnerParameters lp;
  lp.seed = 5;
  lp.exploration.kind = ExplorationKind::gaussian;
  LearnerController learner(p.plant.config.state_size(), p.plant.config.action_size(), lp);
  RandomController random(5);
  const RunResult learned = run_hydra_protocol(learner, p, 5), chance = run_hydra_protocol(random, p, 5);
  double learned_static = 0.0, chance_static = 0.0;
  for (const auto& [n, v] : learned.metrics) {
    if (n == "static_rms_px") learned_static = v;
  }
  for (const auto& [n, v] : chance.metrics) {
    if (n == "static_rms_px") chance_static = v;
  }
  EXPECT_LT(learned_static, 0.8 * chance_static) << learned_static << " vs random " << chance_static;
  EXPECT_GT(learner.client().stats().learned, 1000u);
}

}  // namespace
}  // namespace wirefit::sim

namespace wirefit::sim {
namespace {

double metric(const RunResult& r, const std::string& name) {
  for (const auto& [n, v] : r.metrics) {
    if (n == name) return v;
  }
  ADD_FAILURE() << "no metric " << name;
  return std::nan("");
}

HydraOptions binocular(HydraTarget target) {
  HydraOptions o = quiet();
  EXPECT_EQ(HydraConfig::parse("all/all", o.config), "");
  o.target = target;
  return o;
}

TEST(HydraBinocular, EachCameraTracksOnItsOwn) {
  // A target the right camera sees and the left does not: the right camera's axes follow it, the state
  // is invalid, and the left camera's axes hold what it last reported.
  HydraOptions o = binocular(HydraTarget::static_steps);
  HydraPlant plant(o);
  ASSERT_TRUE(plant.state_valid());
  // State: 4 joints x 2, then left x, left y, right x, right y (error, velocity each).
  ASSERT_EQ(plant.state().size(), 16u);
  // Turn the left camera far to the right until it loses the target; the right camera keeps it.
  const std::vector<double> turn{0.0, 0.0, -1.0, 0.0};
  int steps = 0;
  while (plant.state_valid() && steps < 30) plant.step(turn), ++steps;
  ASSERT_FALSE(plant.state_valid());
  const double held = plant.state()[8];
  EXPECT_NE(held, 0.0);
  // Now turn the right camera slowly: its error changes and is current; the left's stays as it was.
  const std::vector<double> pan_right{0.0, 0.0, -1.0, 0.2};
  for (int i = 0; i < 3; ++i) {
    const double right_before = plant.state()[12];
    plant.step(pan_right);
    const auto right = plant.image(1);
    ASSERT_TRUE(right);
    EXPECT_NEAR(plant.state()[12], (*right)[0] / (o.width / 2.0), 1e-9);
    EXPECT_NE(plant.state()[12], right_before);
    EXPECT_EQ(plant.state()[8], held);
    EXPECT_FALSE(plant.state_valid());
    EXPECT_FALSE(plant.target_in_view());
  }
}

TEST(HydraBinocular, AHeadWhoseCamerasSeeNoCommonPointIsRecentred) {
  // Cameras pointing apart (left turned left, right turned right, to their limits): no point is in view
  // of both, so the experimenter returns the head to rest and puts the target where both see it.
  for (HydraTarget target : {HydraTarget::static_steps, HydraTarget::swing, HydraTarget::elastic}) {
    HydraOptions o = binocular(target);
    HydraPlant plant(o);
    const std::vector<double> apart{0.0, 0.0, 1.0, -1.0};
    for (int i = 0; i < 30; ++i) plant.step(apart);
    ASSERT_GT(plant.joints()[2], plant.joints()[3]);  // pointing apart
    plant.bring_into_view();
    EXPECT_EQ(plant.recentred(), 1u) << hydra_target_name(target);
    EXPECT_EQ(plant.interventions(), 1u);
    EXPECT_TRUE(plant.target_in_view()) << hydra_target_name(target);
    EXPECT_TRUE(plant.state_valid()) << hydra_target_name(target);
    EXPECT_NEAR(plant.joints()[2], -o.rest_verge, 1e-12);
    EXPECT_NEAR(plant.joints()[3], o.rest_verge, 1e-12);
  }
  // A head that still shares a view is left where it is.
  HydraPlant plant(binocular(HydraTarget::static_steps));
  const std::vector<double> converge{0.0, 0.0, -0.3, 0.3};
  for (int i = 0; i < 3; ++i) plant.step(converge);
  const auto pose = plant.joints();
  plant.bring_into_view();
  EXPECT_EQ(plant.recentred(), 0u);
  EXPECT_EQ(plant.joints(), pose);
  EXPECT_TRUE(plant.target_in_view());
}

TEST(HydraBinocular, TheElasticTargetIsCarriedWhereTheCamerasLook) {
  // Put back in view, the weight on elastic hangs there: it does not spring back to where it hung before.
  HydraOptions o = binocular(HydraTarget::elastic);
  HydraPlant plant(o);
  const std::vector<double> up{0.0, 1.0, 0.0, 0.0}, still{0.0, 0.0, 0.0, 0.0};
  for (int i = 0; i < 10; ++i) plant.step(up);  // the head tilts up, away from the weight
  ASSERT_GT(plant.joints()[1], 0.3);
  plant.bring_into_view();
  const auto placed = plant.scene().position;
  EXPECT_GT(placed[2], 0.15);  // placed high, where the tilted head looks
  for (int i = 0; i < 15; ++i) plant.step(still);  // one second, no kick yet (every 1.5 s or more)
  EXPECT_LT(std::hypot(plant.scene().position[0] - placed[0], plant.scene().position[1] - placed[1],
                       plant.scene().position[2] - placed[2]),
            0.01);
  EXPECT_TRUE(plant.target_in_view());
}

TEST(HydraBinocular, ThePdControllerFixatesAndPursuesWithAllFourJoints) {
  // The reference for the 4-joint criterion: PD meets it, random commands do not.
  HydraProtocol p;
  p.plant = binocular(HydraTarget::elastic);
  p.plant.pixel_noise = 0.5;
  p.train = HydraTarget::elastic;
  p.train_actions = 150;
  p.evaluate_seconds = 20.0;
  p.delays = hydra_delays(p.plant.config, 1);
  HydraBaseline pd(p.plant);
  RandomController random(3);
  const RunResult good = run_hydra_protocol(pd, p, 3), bad = run_hydra_protocol(random, p, 3);
  EXPECT_EQ(metric(good, "joints_used"), 4.0);
  EXPECT_LT(metric(good, "static_rms_px"), 20.0);
  EXPECT_LT(metric(good, "static_steady_px"), 3.0);
  EXPECT_GT(metric(good, "swing_in_view_fraction"), 0.8);
  EXPECT_EQ(metric(good, "fixates_and_pursues"), 1.0);
  EXPECT_EQ(metric(good, "cameras_apart_fraction"), 0.0);
  EXPECT_EQ(metric(bad, "fixates_and_pursues"), 0.0);
  EXPECT_GT(metric(bad, "static_rms_px"), 40.0);
}

}  // namespace
}  // namespace wirefit::sim
