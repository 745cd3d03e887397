"""N differential-drive robots, their chassis in pymunk or in the kernel, and static walls.

:class:`DiffDriveWorld` owns the per-robot chassis, wheel state and parameter rows, and
steps everything with the batched kernel of :mod:`annav_gym.physics.core`. It knows
nothing about Gymnasium: tests drive it with voltages and read poses directly.

Robots never collide with each other (one shared, non-zero shape-filter group), only
with walls or with shapes added to the Space later (``collision_shapes=True``); a contact
sets the robot's ``collided`` flag. A world that can have contacts keeps its chassis in a
pymunk Space, which integrates them and resolves the contacts. A world without walls and
without collision shapes has nothing a chassis could touch: there pymunk would only
integrate free bodies, and the kernel does that itself (:func:`core.integrate_chassis`,
the same floating-point operations as pymunk's ``space.step``, so the same numbers to the
bit), with the chassis records in a numpy array and no pymunk call per step, until
someone asks for :attr:`DiffDriveWorld.space` or ``bodies``: from then on pymunk steps
them, as live pymunk bodies (the same numbers again).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymunk
import pymunk.batch as pb

from annav_gym.params import RobotParams
from annav_gym.physics import core
from annav_gym.physics.batch_io import BodyIO
from annav_gym.physics.rows import derive_row
from annav_gym.validation import finite_array, is_number


def _body_setters() -> tuple[Any, ...]:
    """Setters of a body's angle, position, velocity, angular velocity, force and torque.

    The C functions pymunk's own property setters call, called directly when this pymunk
    exposes them (a property assignment costs a few microseconds more per field).
    """
    try:
        from pymunk._chipmunk_cffi import lib

        fns = (lib.cpBodySetAngle, lib.cpBodySetPosition, lib.cpBodySetVelocity,
               lib.cpBodySetAngularVelocity, lib.cpBodySetForce, lib.cpBodySetTorque)  # fmt: skip
        probe = pymunk.Body(1.0, 1.0)
        fns[1](probe._body, (1.5, -2.5))
        if tuple(probe.position) != (1.5, -2.5):
            raise AttributeError("cpBodySetPosition")
        return tuple(lambda body, value, fn=fn: fn(body._body, value) for fn in fns)
    except (ImportError, AttributeError, TypeError):
        names = ("angle", "position", "velocity", "angular_velocity", "force", "torque")
        return tuple(lambda body, value, name=name: setattr(body, name, value) for name in names)


_SETTERS = _body_setters()

ROBOT_COLLISION_TYPE = 1
WALL_COLLISION_TYPE = 2


@dataclass(frozen=True)
class Wall:
    """A static wall segment from ``a`` to ``b`` [m] with half-thickness ``radius_m``."""

    a: tuple[float, float]
    b: tuple[float, float]
    radius_m: float = 0.02

    def __post_init__(self) -> None:
        a, b = finite_array(self.a, (2,)), finite_array(self.b, (2,))
        radius = self.radius_m
        ok_radius = is_number(radius) and math.isfinite(radius) and radius >= 0
        if a is None or b is None or not ok_radius:
            raise ValueError(
                f"Wall needs end points a, b of two finite numbers [m] each and a finite "
                f"radius_m >= 0, got {self!r}"
            )
        object.__setattr__(self, "a", (float(a[0]), float(a[1])))
        object.__setattr__(self, "b", (float(b[0]), float(b[1])))
        object.__setattr__(self, "radius_m", float(radius))


MAX_SUBSTEPS = 1000
"""Most physics substeps per control step (more is a mistake, not a finer simulation)."""


def validate_substeps(control_dt: float, physics_dt: float) -> int:
    """Number of physics substeps per control step; ``ValueError`` unless an integer.

    Args:
        control_dt: Control period [s].
        physics_dt: Physics step [s].
    """
    for name, value in (("control_dt", control_dt), ("physics_dt", physics_dt)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive finite time in s, got {value!r}")
    ratio = control_dt / physics_dt
    if not ratio <= MAX_SUBSTEPS + 0.5:
        raise ValueError(
            f"control_dt={control_dt!r} s must be at most {MAX_SUBSTEPS} physics steps of "
            f"physics_dt={physics_dt!r} s, got a ratio of {ratio!r}"
        )
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ValueError(
            f"control_dt={control_dt!r} s must be an integer multiple of "
            f"physics_dt={physics_dt!r} s (ratio {ratio!r}; a float32 time is not the float)"
        )
    return n


class DiffDriveWorld:
    """N robots in one world (a pymunk Space if it has contacts), stepped by the batched core.

    Args:
        robots: One :class:`RobotParams` per robot (or one, shared by ``n_robots``).
        n_robots: Number of robots when ``robots`` is a single parameter set.
        physics_dt: Physics substep [s].
        walls: Static wall segments (shared by all robots).
        collision_shapes: Give the robots their footprint shapes even without walls (for
            obstacles added to :attr:`space` later, e.g. by the navigation env).
    """

    def __init__(
        self,
        robots: RobotParams | Sequence[RobotParams],
        n_robots: int = 1,
        physics_dt: float = 0.005,
        walls: Sequence[Wall] = (),
        collision_shapes: bool = False,
    ) -> None:
        if isinstance(robots, RobotParams):
            if n_robots < 1:
                raise ValueError(f"n_robots must be >= 1, got {n_robots!r}")
            robots = [robots] * n_robots
        if len(robots) < 1:
            raise ValueError("robots must contain at least one RobotParams")
        validate_substeps(physics_dt, physics_dt)
        self.physics_dt = float(physics_dt)
        self.n = len(robots)
        self.params: list[RobotParams] = list(robots)
        if isinstance(walls, (str, bytes)) or not all(isinstance(w, Wall) for w in walls):
            raise ValueError(f"walls must be a sequence of Wall, got {walls!r}")
        self.walls = tuple(walls)
        self.collision_shapes = bool(collision_shapes)
        self.contacts = bool(self.walls) or self.collision_shapes
        """Whether the robots have shapes that walls or obstacles can touch."""
        self.prm = np.stack([derive_row(p, self.physics_dt) for p in self.params])
        self._derived: dict[int, RobotParams] = dict(enumerate(self.params))
        self.wheel = np.zeros((self.n, core.N_WHEEL))
        self.diag = np.zeros((self.n, core.N_DIAG))
        self.push = np.zeros((self.n, 3))
        self.collided = np.zeros(self.n, dtype=bool)
        self._space: pymunk.Space | None = None
        self._bodies: list[pymunk.Body] = []
        self._pymunk = self.contacts  # (pymunk steps the chassis, else the kernel does)
        self._chassis = np.zeros((self.n, 6))
        self._force = np.zeros((self.n, 3))
        if self.contacts:
            self._build_space()

    def _build_space(self) -> None:
        space = self._space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.damping = 1.0
        self._shapes: dict[pymunk.Shape, int] = {}
        for k, prm in enumerate(self.params):
            body = pymunk.Body(prm.chassis.mass_kg, prm.chassis.yaw_inertia_kgm2)
            space.add(body)
            if self.contacts:
                shape = self._footprint(body, prm)
                space.add(shape)
                self._shapes[shape] = k
            self._bodies.append(body)
        for wall in self.walls:
            seg = pymunk.Segment(space.static_body, wall.a, wall.b, wall.radius_m)
            seg.collision_type = WALL_COLLISION_TYPE
            seg.friction = 0.5
            space.add(seg)
        _ = space.static_body  # (the static body joins the Space now: BodyIO's set is final)
        space.on_collision(ROBOT_COLLISION_TYPE, WALL_COLLISION_TYPE, begin=self._on_hit)
        self.io = BodyIO(space)
        ids = pb.Buffer()
        pb.get_space_bodies(space, pb.BodyFields.BODY_ID, ids)
        order = list(memoryview(ids.int_buf()).cast("P"))[: self.n]
        if order != [b.id for b in self._bodies]:
            raise RuntimeError("pymunk body iteration order differs from insertion order")
        self._force = self.io.force

    @property
    def space(self) -> pymunk.Space:
        """The pymunk Space of the robots' chassis (bodies in robot order).

        In a world with contacts pymunk steps the chassis from the start. In one without
        (no walls, ``collision_shapes=False``) the kernel steps them until the first
        access of ``space`` or :attr:`bodies`, which builds the Space, puts the chassis
        into its bodies and leaves the stepping to pymunk from then on (the same numbers:
        the kernel's update is pymunk's), so the bodies are live. They have no shapes:
        nothing added to the Space can touch them (use ``collision_shapes=True``).
        """
        if self._space is None:
            self._hand_over()
        return self._space  # type: ignore[return-value]

    @property
    def bodies(self) -> list[pymunk.Body]:
        """The robots' pymunk bodies (see :attr:`space`)."""
        _ = self.space
        return self._bodies

    def _hand_over(self) -> None:
        """Build the Space of a world without contacts and let pymunk step the chassis."""
        self._build_space()
        self._set_bodies(self._chassis)
        self._pymunk = True

    def _set_bodies(self, chassis: Any) -> None:
        """Write (N, 6) chassis records ``[angle, x, y, vx, vy, omega]`` into the bodies."""
        set_angle, set_position, set_velocity, set_omega, *_ = _SETTERS
        rows = np.asarray(chassis, dtype=np.float64).tolist()
        for body, (th, x, y, vx, vy, om) in zip(self._bodies, rows, strict=True):
            set_angle(body, th)
            set_position(body, (x, y))
            set_velocity(body, (vx, vy))
            set_omega(body, om)

    # ---------------------------------------------------------------- pickling
    def __getstate__(self) -> dict[str, Any]:
        """Constructor arguments and dynamic state (pymunk objects are rebuilt)."""
        return {
            "params": self.params,
            "physics_dt": self.physics_dt,
            "walls": self.walls,
            "collision_shapes": self.collision_shapes,
            "chassis": self.chassis().copy(),
            "wheel": self.wheel,
            "diag": self.diag,
            "push": self.push,
            "collided": self.collided,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        DiffDriveWorld.__init__(
            self,
            state["params"],
            physics_dt=state["physics_dt"],
            walls=state["walls"],
            collision_shapes=state.get("collision_shapes", False),
        )
        if "chassis" in state:
            chassis = state["chassis"]
        else:  # (pickled before the kernel stepped chassis: one tuple per pymunk body)
            chassis = [(a, *p, *v, w) for p, a, v, w in state["bodies"]]
        if self._pymunk:
            self._set_bodies(chassis)
        else:
            self._chassis[:] = chassis
        for name in ("wheel", "diag", "push", "collided"):
            getattr(self, name)[:] = state[name]

    # ---------------------------------------------------------------- set-up
    @staticmethod
    def _footprint(body: pymunk.Body, prm: RobotParams) -> pymunk.Poly:
        c = prm.chassis
        # body origin = centre of mass; the footprint centre sits at footprint_offset_m
        # from the axle, the axle at -com_offset_m from the centre of mass.
        cx = c.footprint_offset_m - c.com_offset_m
        hl, hw = 0.5 * c.length_m, 0.5 * c.width_m
        verts = [(cx - hl, -hw), (cx + hl, -hw), (cx + hl, hw), (cx - hl, hw)]
        shape = pymunk.Poly(body, verts)
        shape.collision_type = ROBOT_COLLISION_TYPE
        shape.filter = pymunk.ShapeFilter(group=1)
        shape.friction = 0.5
        return shape

    def _on_hit(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        for shape in arbiter.shapes:
            k = self._shapes.get(shape)
            if k is not None:
                self.collided[k] = True

    def set_params(self, k: int, params: RobotParams) -> None:
        """Change robot ``k``'s physical parameters now (e.g. a payload jump)."""
        if params is self.params[k]:
            return  # (the same robot again, as every reset of a fixed-parameter env)
        self.params[k] = params
        if self._pymunk:
            body = self._bodies[k]
            body.mass = params.chassis.mass_kg
            body.moment = params.chassis.yaw_inertia_kgm2
        if params != self._derived.get(k):
            self.prm[k] = derive_row(params, self.physics_dt)
            self._derived[k] = params

    def reset(
        self, k: int, pose: Sequence[float] | np.ndarray, velocity: Sequence[float] = (0.0, 0.0)
    ) -> None:
        """Place robot ``k`` at axle pose ``[x, y, theta]`` moving at ``[v, w]``, motors idle.

        The wheels start rolling without slip at the given velocity, currents at zero.
        """
        self.reset_many([k], [pose], [velocity])

    def reset_many(
        self,
        robots: Sequence[int],
        poses: Sequence[Sequence[float] | np.ndarray] | np.ndarray,
        velocities: Sequence[Sequence[float] | np.ndarray] | np.ndarray | None = None,
    ) -> None:
        """:meth:`reset` robots ``robots[j]`` to ``poses[j]`` (and ``velocities[j]``) at once."""
        set_angle, set_position, set_velocity, set_omega, set_force, set_torque = _SETTERS
        chassis = self._chassis
        for j, k in enumerate(robots):
            x, y, th = (float(v) for v in poses[j])
            v, w = (0.0, 0.0) if velocities is None else (float(u) for u in velocities[j])
            prm = self.params[k]
            axle_x = -prm.chassis.com_offset_m
            c, s = math.cos(th), math.sin(th)
            com = (x - c * axle_x, y - s * axle_x)
            # velocity of the centre of mass: v along heading plus w x r_(axle->com)
            vel = (v * c + w * s * axle_x, v * s - w * c * axle_x)
            r, b = prm.wheel.radius_m, 0.5 * prm.wheel.track_m
            self.wheel[k] = ((v - w * b) / r, (v + w * b) / r, 0.0, 0.0)
            if not self._pymunk:
                # what pymunk reports after cpBodySetPosition: the position, read back
                # through the body's transform, which never gives -0.0 (0.0 + turns it)
                chassis[k] = (th, com[0] + 0.0, com[1] + 0.0, vel[0], vel[1], w)
                continue
            body = self._bodies[k]
            set_angle(body, th)
            set_position(body, com)
            set_velocity(body, vel)
            set_omega(body, w)
            set_force(body, (0.0, 0.0))
            set_torque(body, 0.0)
            if self.walls:  # (space.step reindexes the rest before its collision query)
                self.space.reindex_shapes_for_body(body)
        self.push[robots] = 0.0
        self.diag[robots] = 0.0
        self.collided[robots] = False

    # ---------------------------------------------------------------- stepping
    def chassis(self) -> np.ndarray:
        """(N, 6) chassis records ``[angle, x, y, vx, vy, omega]``, a shared view.

        SI, world frame, at the centre of mass; current after every step and reset.
        """
        return self.io.read()[: self.n] if self._pymunk else self._chassis

    def step(
        self,
        volts: np.ndarray,
        n_substeps: int = 1,
        between: Callable[[float], None] | None = None,
    ) -> None:
        """Advance all robots by ``n_substeps`` physics steps with constant voltages.

        Args:
            volts: (N, 2) float64 motor voltages [V]; the supply clips them to +/- V_max.
            n_substeps: Number of physics substeps (the control period / physics_dt).
            between: Called before every substep but the first with the time since the
                first one started [s] (it may change :attr:`push`).
        """
        self.diag[:] = 0.0
        dt = self.physics_dt
        if not self._pymunk and between is None:
            core.substeps(self._chassis, self.wheel, self.prm, volts, self.push, dt,
                          self._force, self.diag, n_substeps)  # fmt: skip
            return
        for j in range(n_substeps):
            if j and between is not None:
                between(j * dt)
            if not self._pymunk:  # (checked each substep: ``between`` may hand over)
                core.substep(self._chassis, self.wheel, self.prm, volts, self.push, dt,
                             self._force, self.diag, True)  # fmt: skip
                continue
            core.substep(self.io.read(), self.wheel, self.prm, volts, self.push, dt,
                         self._force, self.diag)  # fmt: skip
            self.io.write_forces()
            self.space.step(dt)

    # ---------------------------------------------------------------- read-out
    def kinematics(self) -> np.ndarray:
        """(N, 6) axle pose and body-frame velocity: [x, y, theta, v, v_lat, w] (SI).

        Returns a new array; ``theta`` is the accumulated (unwrapped) yaw.
        """
        out = np.empty((self.n, 6))
        core.kinematics(self.chassis(), self.prm, out)
        return out

    def kinetic_energy(self) -> np.ndarray:
        """(N,) kinetic energy of chassis and spinning wheels/rotors [J]."""
        st = self.chassis()
        m, inertia = self.prm[:, core.P["mass"]], self.prm[:, core.P["inertia"]]
        j_w = self.prm[:, core.P["j_w"]]
        v2 = st[:, core.B_VX] ** 2 + st[:, core.B_VY] ** 2
        spin = self.wheel[:, 0] ** 2 + self.wheel[:, 1] ** 2
        return 0.5 * (m * v2 + inertia * st[:, core.B_OMEGA] ** 2 + j_w * spin)

    def magnetic_energy(self) -> np.ndarray:
        """(N,) energy stored in the armature inductances, ``L (i_l^2 + i_r^2) / 2`` [J]."""
        ind = self.prm[:, core.P["inductance"]]
        return 0.5 * ind * (self.wheel[:, 2] ** 2 + self.wheel[:, 3] ** 2)
