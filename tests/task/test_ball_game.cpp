// The ball-bouncing game's physics (Fortineau 2020 eq. 1-2) against closed forms: free fall's
// impact time, the restitution law and momentum at impact, the apex and the bounce period.
#include <gtest/gtest.h>

#include <cmath>

#include "rehab/task/ball_game.hpp"

using rehab::task::BallGame;
using rehab::task::BallGameParams;

TEST(BallGame, DroppedBallHitsAtTheFreeFallTimeWhateverTheStep) {
  const double h0 = 0.9, g = 9.81;
  for (double dt : {0.01, 0.001, 0.0007}) {
    BallGame game(BallGameParams{});
    game.reset(h0, 0.0, 0.0, 0.0);
    int steps = 0;
    while (game.impacts() == 0 && steps < 100000) {
      game.step(dt, 0.0);
      ++steps;
    }
    ASSERT_EQ(game.impacts(), 1) << dt;
    EXPECT_NEAR(game.last_impact_time(), std::sqrt(2.0 * h0 / g), 1e-12) << dt;
    EXPECT_NEAR(game.last_pre_velocity(), -std::sqrt(2.0 * g * h0), 1e-9) << dt;
  }
}

TEST(BallGame, ImpactConservesMomentumAndObeysRestitution) {
  // A paddle moving up at 1.2 m/s meets the falling ball; eq. (2) must satisfy both laws with
  // the paddle's implied post-impact velocity pd+ = pd- + m_b (zd- - zd+) / m_p.
  BallGameParams p;
  p.ball_mass = 0.2;
  p.paddle_mass = 0.8;
  p.restitution = 0.6;
  BallGame game(p);
  game.reset(0.5, 0.0, 0.0, 1.2);
  const double dt = 0.001;
  double paddle = 0.0;
  while (game.impacts() == 0) {
    paddle += 1.2 * dt;
    game.step(dt, paddle);
  }
  const double pre = game.last_pre_velocity(), post = game.last_post_velocity();
  const double pd = game.last_paddle_velocity();
  EXPECT_NEAR(pd, 1.2, 1e-9);
  const double pd_post = pd + p.ball_mass * (pre - post) / p.paddle_mass;
  EXPECT_NEAR(post - pd_post, -p.restitution * (pre - pd), 1e-12);
  EXPECT_NEAR(p.ball_mass * post + p.paddle_mass * pd_post, p.ball_mass * pre + p.paddle_mass * pd,
              1e-12);
}

TEST(BallGame, StillPaddleBounceHasTheClosedFormApexAndPeriod) {
  // A heavy still paddle: zd+ = -alpha zd- (eq. 2 with m_p >> m_b), so the apex falls by alpha^2
  // per bounce and consecutive impacts are 2 zd+ / g apart, i.e. f = g / (2 zd+) (sec. II-A.2).
  BallGameParams p;
  p.paddle_mass = 1e9;
  BallGame game(p);
  const double h0 = 1.0;
  game.reset(h0, 0.0, 0.0, 0.0);
  double t1 = 0.0, post1 = 0.0;
  while (game.impacts() < 2) {
    if (game.step(0.001, 0.0) && game.impacts() == 1) {
      t1 = game.last_impact_time();
      post1 = game.last_post_velocity();
      EXPECT_NEAR(game.last_apex(), p.restitution * p.restitution * h0, 1e-6);
    }
  }
  EXPECT_NEAR(post1, p.restitution * std::sqrt(2.0 * p.gravity * h0), 1e-6);
  EXPECT_NEAR(game.last_impact_time() - t1, 2.0 * post1 / p.gravity, 1e-9);
}
