"""The fairness protocol: what every engine is given, identically where the engine allows.

Recorded with every result (``Backend.settings()`` adds each engine's realisation of it).

- Time step: 1 ms for every engine (``DEFAULT_TIMESTEP``).
- Gravity 9.81 m/s^2 along -z; a flat floor at z = 0; Coulomb friction 1.0 on feet and floor.
- Self-collision is *measured* on the one shared pair list (robots/nao/collision_pairs.py) and
  not simulated: robot geometry collides with the floor only, in every engine.
- Joint position limits are enforced by every engine (DART only when asked: we ask).
- Servos: every actuated joint tracks its target like a first-order velocity servo with time
  constant ``SERVO_TIME_CONSTANT``: desired joint velocity = (target - q) / tau, with torque
  bounded by the joint's effort limit from robots/nao. PyBullet (POSITION_CONTROL with
  positionGain = dt / tau, velocityGain = 1) and DART (SERVO actuators commanded with that
  velocity every step) realise exactly this as velocity constraints; MuJoCo's position
  actuator is a PD law, given kp = kv / tau and kv = ``MUJOCO_SERVO_DAMPING``: the same
  first-order law (tau = kv / kp) with the same torque bound, but with a finite damping gain
  where the constraint servos have an unbounded one. MuJoCo integrates kp explicitly: at
  kp = 1000 N m/rad and 1 ms the robot rocks itself over during a slow squat (it stands at
  0.25 ms), at kp = 200 it tracks as the others do (tests/test_dynamics.py).
- The shared hip yaw-pitch motor: MuJoCo and DART actuate LHipYawPitch and couple
  RHipYawPitch to it (joint equality / mimic); PyBullet has no mimic joints, so both hip
  yaw-pitch joints get the same target and each its own servo.
"""

from __future__ import annotations

DEFAULT_TIMESTEP = 1e-3  # [s]
GRAVITY = 9.81  # [m/s^2]
FRICTION = 1.0  # Coulomb coefficient, feet and floor
SERVO_TIME_CONSTANT = 0.005  # [s] tau of the velocity servo every joint tracks its target with
MUJOCO_SERVO_DAMPING = 1.0  # [N m s/rad] kv of MuJoCo's position actuators; kp = kv / tau = 200
DIVERGENCE_SPEED = 200.0  # [rad/s] a joint faster than this means the engine has diverged

PROTOCOL = {
    "timestep_s": DEFAULT_TIMESTEP,
    "gravity_m_s2": GRAVITY,
    "friction": FRICTION,
    "servo": "velocity servo: qdot_des = (target - q) / tau, torque bounded by effort limit",
    "servo_time_constant_s": SERVO_TIME_CONSTANT,
    "self_collision": "measured on the shared pair list, not simulated",
    "joint_limits": "enforced by every engine",
    "divergence_speed_rad_s": DIVERGENCE_SPEED,
}
