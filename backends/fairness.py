"""The fairness protocol: what every engine is given, identically where the engine allows.

Recorded with every result (``Backend.settings()`` adds each engine's realisation of it).

- Time step: 1 ms for every engine (``DEFAULT_TIMESTEP``).
- Gravity 9.81 m/s^2 along -z; a flat floor at z = 0; Coulomb friction 1.0 on feet and floor.
- Self-collision is *measured* on the one shared pair list (robots/nao/collision_pairs.py) and
  not simulated: robot geometry collides with the floor only, in every engine.
- Joint position limits are enforced by every engine (DART only when asked: we ask). Joint
  velocity limits are measured, not enforced, in every engine: DART's servo otherwise caps
  its velocity at the joint's limit where PyBullet's and MuJoCo's do not (a step response
  peaks at 8.27 rad/s in DART and 11 in the others), so it is lifted, like PyBullet's own cap.
- Servos: every actuated joint tracks its target like a first-order velocity servo with time
  constant ``SERVO_TIME_CONSTANT``: desired joint velocity = (target - q) / tau, with torque
  bounded by the joint's effort limit from robots/nao. PyBullet (POSITION_CONTROL with
  positionGain = dt / tau, velocityGain = 1) and DART (SERVO actuators commanded with that
  velocity every step) realise exactly this as velocity constraints; MuJoCo's position
  actuator is a PD law, given kp = kv / tau and kv = ``MUJOCO_SERVO_DAMPING`` (legs 3, upper body
  1: :func:`mujoco_servo_damping`): the same
  first-order law (tau = kv / kp) with the same torque bound, but with a finite damping gain
  where the constraint servos have an unbounded one. MuJoCo runs its ``discrete`` integrator,
  which takes the actuators' stiffness implicitly (its ``implicitfast`` takes kp explicitly:
  at kp = 1000 N m/rad and 1 ms the robot rocked itself over during a slow squat). Measured on
  the refined dances (4 clips x seeds 0-4) under ``implicitfast``, MuJoCo's NAO rocked onto
  one foot (CoP at the sole's edge in 14 of 20, feet sliding up to 68 mm) where PyBullet and
  DART stood flat; under ``discrete`` 3 of 20 touch the edge and the feet slide <= 16 mm: the
  difference was configuration, not physics. Those three rocked from foot to foot where the
  dance put the ZMP outboard of an ankle (a compliant contact lets a sole loaded on its outer
  edge pivot); the refined dance keeps it between the ankles' lines (dancebench.refine.dance
  SOLE_LOAD) and all 20 stand flat.
- Targets: the replay gives every engine the trajectory's samples (100 Hz) linearly
  interpolated at every engine step (``TARGETS``), so each servo tracks a continuous
  reference. Held for the 10 ms between samples instead, the 5 ms servos chased a staircase:
  accelerations the trajectory does not ask for, measured on a refined pirouette as the CoP
  at the edge of the soles 21-36 % of the time in PyBullet and DART (0 % interpolated, the
  commanded whole-body ZMP 35 mm inside) and feet sliding 37 mm (5 mm).
- Contacts: each sample's floor contacts are the mean over its engine steps (``CONTACTS``):
  the mean normal force on each foot and the centre of pressure of the summed floor wrench
  of the 10 ms, not the last 1 ms step's. A rigid contact (DART, PyBullet) hops between a
  sole's corners from step to step (measured in DART on a refined salsa: the CoP at the heel
  edge one step, at the toe edge the next, mid-sole on average); one step read every 10 ms
  put the CoP at the edge of a sole in 4 of 20 refined dances standing flat (0 averaged).
- Each engine's solver settings are the protocol's too (:data:`ENGINE_SETTINGS`): set
  explicitly, not left at a default, and read back from the engine after loading
  (``Backend.settings()``); a backend whose engine runs with anything else refuses to start.
- Per robot (its description, ``robots/<name>/model.json``): MuJoCo's servo damping
  (``servo_damping``) and PyBullet's constraint solver (``pybullet_solver``). NAO and OP3
  keep PyBullet's sequential impulse at 50 iterations; for G1 (33 kg on 29 joints) those
  iterations do not converge: the robot rocked toe to heel at 8 Hz, its CoP at the soles'
  edges where the commanded ZMP stays 25 mm inside, and it takes 1000 iterations (10x the
  time) to agree with PyBullet's direct MLCP solver, Dantzig (the LCP solver DART runs), with
  a global CFM of :data:`DANTZIG_CFM`, which G1 uses: its CoP then follows the commanded ZMP
  as DART's does (``tests/test_robots.py``), and the run is faster.
- The shared hip yaw-pitch motor: MuJoCo and DART actuate LHipYawPitch and couple
  RHipYawPitch to it (joint equality / mimic); PyBullet has no mimic joints, so both hip
  yaw-pitch joints get the same target and each its own servo.
"""

from __future__ import annotations

DEFAULT_TIMESTEP = 1e-3  # [s]
GRAVITY = 9.81  # [m/s^2]
FRICTION = 1.0  # Coulomb coefficient, feet and floor
SERVO_TIME_CONSTANT = 0.005  # [s] tau of the velocity servo every joint tracks its target with
#: PyBullet's global constraint force mixing under its Dantzig solver (a robot's
#: ``pybullet_solver``): the least regularisation that keeps G1's system solvable
DANTZIG_CFM = 1e-6
#: [N m s/rad] kv of MuJoCo's position actuators (kp = kv / tau), by what the joint moves: the
#: legs carry the body (about the ankle ~0.3 kg m^2: at kv = 1 a stance leg sags, the torso
#: rolls 1 deg in single support and a stepping NAO fell by its fifth step; at kv = 5 the feet
#: (the light ankle links) vibrate: the standing dance of 05_02 turned 10.6 deg and slipped
#: 89 mm, the stepping salsa turned 5-7 deg; kv = 3: 0.3 and 2.4 deg, slip under 1 mm, the
#: CoP >= 8 mm inside on the four clips, where kv = 2 let it reach the edge); the arms, head
#: and hands move ~1e-3 kg m^2 or less (at kv = 5 their servos ring against the 1 ms step and
#: the vibration turned a standing NAO 17 deg on the spot over the salsa; at kv = 1, 0.05
#: deg). kv = 10 is unstable at 1 ms.
MUJOCO_SERVO_DAMPING = {"legs": 3.0, "upper body": 1.0}
_LEG_PARTS = ("Hip", "Knee", "Ankle")


def mujoco_servo_damping(joint: str, robot=None) -> float:
    """kv [N m s/rad] of MuJoCo's position actuator of ``joint`` of ``robot`` (a
    :class:`~dancebench.robots.model.RobotModel`; NAO's :data:`MUJOCO_SERVO_DAMPING` when
    None): its ``servo_damping`` on the joints between the root and a foot, and on the
    others."""
    if robot is None:
        leg = any(part in joint for part in _LEG_PARTS)
        return MUJOCO_SERVO_DAMPING["legs" if leg else "upper body"]
    legs, upper_body = robot.servo_damping
    return legs if joint in robot.leg_joints else upper_body
DIVERGENCE_SPEED = 200.0  # [rad/s] a joint faster than this means the engine has diverged
TARGETS = "trajectory samples linearly interpolated at every engine step"
CONTACTS = "floor contacts of each sample: the mean over its engine steps"

PROTOCOL = {
    "timestep_s": DEFAULT_TIMESTEP,
    "gravity_m_s2": GRAVITY,
    "friction": FRICTION,
    "servo": "velocity servo: qdot_des = (target - q) / tau, torque bounded by effort limit",
    "servo_time_constant_s": SERVO_TIME_CONSTANT,
    "targets": TARGETS,
    "contacts": CONTACTS,
    "self_collision": "measured on the shared pair list, not simulated",
    "joint_limits": "enforced by every engine",
    "divergence_speed_rad_s": DIVERGENCE_SPEED,
}

#: What each engine must report, read back after loading (``Backend.settings()``), besides
#: the time step and gravity. Names are the engines' own.
ENGINE_SETTINGS: dict[str, dict[str, object]] = {
    "mujoco": {
        "integrator": "mjINT_DISCRETE",
        # Pyramidal (MuJoCo's default) or elliptic with impratio 10 (its documented remedy
        # for slip): neither slips less on every dance (README, `dancebench sensitivity`).
        "cone": "mjCONE_PYRAMIDAL",
        "impratio": 1.0,
        "solver": "mjSOL_NEWTON",
        "iterations": 100,
        "tolerance": 1e-8,
        "noslip_iterations": 0,
    },
    "pybullet": {"numSolverIterations": 50, "numSubSteps": 0},
    "dart": {"lcp_solver": "DantzigBoxedLcpSolver", "secondary_lcp_solver": "PgsBoxedLcpSolver"},
}

#: Each engine's documented alternatives to its contact setting (``dancebench sensitivity``):
#: name -> backend options (``dancebench.backends.make(name, **options)``).
ALTERNATIVES: dict[str, dict[str, dict[str, object]]] = {
    "mujoco": {
        "elliptic_cone": {"cone": "elliptic", "impratio": 10.0},
        "noslip": {"noslip_iterations": 10},
        "implicitfast_integrator": {"integrator": "implicitfast"},
    },
    "pybullet": {"solver_iterations_200": {"solver_iterations": 200}, "erp_0.8": {"erp": 0.8}},
    "dart": {"pgs_lcp": {"lcp_solver": "pgs"}},
}


def alternatives(engine: str, robot=None) -> dict[str, dict[str, object]]:
    """:data:`ALTERNATIVES` of ``engine`` for ``robot`` (a RobotModel; NAO's when None): for
    PyBullet also the constraint solver the robot does not use (``dantzig_mlcp`` for a
    sequential-impulse robot, ``sequential_impulse`` for a Dantzig one, which has no
    iteration count to raise)."""
    out = dict(ALTERNATIVES.get(engine, {}))
    if engine == "pybullet":
        if robot is not None and robot.pybullet_solver == "dantzig":
            out.pop("solver_iterations_200")
            out["sequential_impulse"] = {"solver": "si"}
        else:
            out["dantzig_mlcp"] = {"solver": "dantzig"}
    return out


#: How an option changes what the engine reports: option -> (settings key, value map).
_OPTION_SETTINGS: dict[str, tuple[str, dict[str, str] | None]] = {
    "cone": ("cone", {"elliptic": "mjCONE_ELLIPTIC", "pyramidal": "mjCONE_PYRAMIDAL"}),
    "integrator": ("integrator", {"implicitfast": "mjINT_IMPLICITFAST",
                                  "discrete": "mjINT_DISCRETE"}),  # fmt: skip
    "impratio": ("impratio", None),
    "noslip_iterations": ("noslip_iterations", None),
    "solver_iterations": ("numSolverIterations", None),
    "lcp_solver": ("lcp_solver", {"pgs": "PgsBoxedLcpSolver",
                                  "dantzig": "DantzigBoxedLcpSolver"}),  # fmt: skip
}


def expected_settings(engine: str, timestep: float = DEFAULT_TIMESTEP, options=None) -> dict:
    """What ``engine`` must read back after loading with ``timestep`` [s] and backend
    ``options``: the protocol's values with the options' changes."""
    out: dict[str, object] = {"timestep_s": float(timestep), "gravity_m_s2": GRAVITY,
                              **ENGINE_SETTINGS[engine]}  # fmt: skip
    for name, value in (options or {}).items():
        if name in _OPTION_SETTINGS:
            key, table = _OPTION_SETTINGS[name]
            out[key] = table[value] if table else value
    if out.get("lcp_solver") == "PgsBoxedLcpSolver":
        out["secondary_lcp_solver"] = "DantzigBoxedLcpSolver"  # the two swap places
    return out


def mismatches(reported: dict, expected: dict) -> dict:
    """``{key: (expected, reported)}`` for every expected setting the engine does not report
    as given (floats compared to 1e-12 relative: engines store some as float32 or recompute
    them)."""
    out = {}
    for key, want in expected.items():
        got = reported.get(key)
        if isinstance(want, float) and isinstance(got, int | float):
            same = abs(float(got) - want) <= 1e-12 * max(abs(want), 1e-300) or got == want
        else:
            same = got == want
        if not same:
            out[key] = (want, got)
    return out
