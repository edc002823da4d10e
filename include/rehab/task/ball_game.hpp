// The ball-bouncing game's virtual environment (Fortineau 2020 sec. II-A): a ball on a vertical
// line above a paddle whose height follows the handle (times a scale factor).
//   flight:  z(t) = -g t^2 / 2 + zd_k+ t + z_k                                             (1)
//   impact:  zd_k+ = ((m_b - alpha m_p) zd_k- + (1 + alpha) m_p pd_k) / (m_b + m_p)            (2)
// Eq. (2) is garbled in the text conversion; it is rebuilt from momentum conservation,
// m_b zd+ + m_p pd+ = m_b zd- + m_p pd-, and Newton's restitution law, zd+ - pd+ = -alpha
// (zd- - pd-), solved for zd+ (it matches the terms the text keeps). The paddle is driven by the
// hand, so its motion is imposed: eq. (2) updates the ball only. Between impacts the flight is
// exact; an impact inside a step is found at the crossing time of the ball and the (linearly
// moving) paddle, and the rest of the step is flown from there. Real-time safe.
#pragma once

namespace rehab::task {

struct BallGameParams {
  double gravity = 9.81;       ///< g [m/s^2] (Table I)
  double restitution = 0.6;    ///< alpha [-] (Table I)
  double ball_mass = 0.1;      ///< m_b [kg]
  double paddle_mass = 1.0;    ///< m_p [kg]
  double target_height = 0.9;  ///< h [m] above the paddle's rest height (Table I: 0.8-1.0)
};

class BallGame {
 public:
  explicit BallGame(const BallGameParams& p) : p_(p) {}
  /// Ball at height z [m] with velocity zd [m/s]; the paddle at p with velocity pd.
  void reset(double z, double zd, double paddle, double paddle_velocity);
  /// Advances by dt [s]; the paddle moves linearly from its last height to `paddle` (its
  /// velocity over the step is (paddle - last) / dt). Returns true if the ball was hit.
  bool step(double dt, double paddle);

  double ball_height() const { return z_; }
  double ball_velocity() const { return zd_; }
  /// Collisions since reset. A ball resting on a rising paddle collides on every step, so this
  /// is not a count of bounces: the ball session counts those from the impacts' times, a re-hit
  /// closer than 0.2 s to the last one being the same bounce (experiments/fortineau/bounce.cpp).
  int impacts() const { return impacts_; }
  /// Of the last impact: time since reset [s], the ball's velocity just before and after [m/s],
  /// the paddle's velocity and the height the ball will reach, z_k + zd+^2 / (2 g) [m].
  double last_impact_time() const { return t_impact_; }
  double last_pre_velocity() const { return pre_; }
  double last_post_velocity() const { return post_; }
  double last_paddle_velocity() const { return paddle_velocity_at_impact_; }
  double last_apex() const { return apex_; }
  const BallGameParams& params() const { return p_; }

 private:
  BallGameParams p_;
  double t_ = 0.0, z_ = 0.0, zd_ = 0.0, paddle_ = 0.0;
  int impacts_ = 0;
  double t_impact_ = 0.0, pre_ = 0.0, post_ = 0.0, paddle_velocity_at_impact_ = 0.0, apex_ = 0.0;
};

}  // namespace rehab::task
