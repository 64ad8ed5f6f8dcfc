"""Actuated bipedal spring-mass walking model and its gait optimizer (paper: "References").

Paper: "References" — the task-space references come from an actuated spring-mass
model (Green et al., "Learning Spring Mass Locomotion"); its optimizer is not public,
so tsloco builds its own with CasADi + IPOPT.

Model (3D, Cassie scale):

* a point mass ``m`` at the CoM p = (x, y, z), gravity −z;
* two massless telescoping legs from the CoM to point feet on the ground; each has
  a linear series spring (stiffness ``k``) and a leg-length actuator u that shifts
  the spring's rest length: leg force along the leg F = k (l0 + u − |p − f|) ≥ 0
  (unilateral), acting on the mass along (p − f) / |p − f|;
* the leg angle is set at touchdown (the foothold f is a decision variable; a leg
  touches down and lifts off at its rest length, F = 0, so forces are continuous);
* footholds at y = ±``half_width`` (0.10 m, what the authors used) from the CoM's
  mean path; the CoM sways laterally as the 3D leg forces dictate.

Contact schedule (phase 0 = left lift-off, conventions.md): right single stance,
double support (left touchdown at 0.5 − D/2), then the mirror image (left single
stance, double support with right touchdown at 1 − D/2). Gaits are left/right
symmetric, so only the half cycle [0, 0.5) is optimized: at phase 0.5 the state must
be the mirror image (y → −y, legs swapped) of the state at phase 0, advanced by one
step v·T/2. Period T and double-support fraction D are *set per speed* (a smooth
schedule fitted to the authors' library, :func:`gait_timing`), not decision
variables: they define the contact timing the controller and reward rely on.

Optimizer: multiple shooting, RK4 on a fixed time grid (``n_single`` intervals of
single stance, ``n_double`` of double support), actuator rate u̇ piecewise constant
per interval. Objective: actuator effort,
∫ Σ_stance legs [(F u̇ / mg)² + α u̇² + β u²] dt — squared actuator power, a small
rate penalty, and a pull of the actuator toward the nominal rest length (so the
spring, not the actuator, carries the gait wherever it can) — subject to the
dynamics, mirror periodicity, F ≥ 0 and the friction cone |F_xy| ≤ μ F_z at every
node, F = 0 at touchdown and lift-off, |u| ≤ ``actuator_range``. The dynamics,
objective and constraints are time-reversible, so the stance is constrained to be
symmetric about mid single stance and mid double support (``time_symmetric``); this
removes mirror-image local minima. Speeds are solved by continuation from 1.0 m/s
(warm start from the neighbouring speed; a cold start if that fails).

Stiffness and rest length (k = 10 kN/m, l0 = 0.93 m, k·l0/(mg) ≈ 28) were chosen
among a few values (6.3–20 kN/m) as the best overall match to the authors' library
(peak forces, CoM heights, mid-stance unloading at high speed); see docs/references.md.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

GRAVITY = 9.81


@dataclass(frozen=True)
class SpringMassParams:
    """Parameters of the model, the schedule and the optimizer (stored in the library)."""

    mass: float = 33.312  # kg: the MuJoCo Cassie model's total mass
    gravity: float = GRAVITY
    stiffness: float = 10000.0  # N/m, leg series spring
    rest_length: float = 0.93  # m, nominal leg rest length (u = 0)
    half_width: float = 0.10  # m, lateral foothold offset from the CoM's mean path
    friction: float = 0.7  # friction coefficient of the cone constraint
    actuator_range: float = 0.15  # m, |u| bound
    max_leg_length: float = 0.95  # m, CoM-to-foot reach of a stance leg (Cassie's kinematics)
    n_single: int = 48  # shooting intervals in single stance (per half cycle)
    n_double: int = 16  # shooting intervals in double support
    power_weight: float = 1.0  # weight of (F u̇ / mg)²
    rate_weight: float = 1e-3  # α: weight of u̇² (m²/s²)
    length_weight: float = 10.0  # β: weight of u² (1/s² after normalization)
    # impose the time-reversal symmetry of the stance about mid single / mid double
    # support (the dynamics, objective and constraints are time-reversible)
    time_symmetric: bool = True
    # gait timing schedule (fitted to the authors' library, cassie-facts.md):
    # T(v) = c0 + c1 v + c2 v², D(v) = d0 + d1 v  (D: double-support fraction of the cycle)
    period_coeffs: tuple[float, float, float] = (0.80, 0.008, -0.013)
    double_support_coeffs: tuple[float, float] = (0.26, -0.015)
    # the bouncing library (reference=bouncing): a prescribed vertical excursion, polynomials in
    # v of the CoM height at mid double support (its lowest) and at mid single stance (its
    # highest), and the stance leg's force at mid single stance at most ``trough_force`` · mg.
    # Empty / None: free (the effort-minimal default library).
    com_bottom_coeffs: tuple[float, ...] = ()
    com_top_coeffs: tuple[float, ...] = ()
    trough_force: float | None = None

    _BOUNCE_KEYS = ("com_bottom_coeffs", "com_top_coeffs", "trough_force")

    def to_dict(self) -> dict:
        d = asdict(self)
        for k in ("period_coeffs", "double_support_coeffs", "com_bottom_coeffs", "com_top_coeffs"):
            d[k] = list(d[k])
        for k in self._BOUNCE_KEYS:  # unset: left out, so the default library's hash is as before
            if not d[k] and d[k] != 0:
                del d[k]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "SpringMassParams":
        d = dict(d)
        for k in ("period_coeffs", "double_support_coeffs", "com_bottom_coeffs", "com_top_coeffs"):
            if k in d:
                d[k] = tuple(d[k])
        return cls(**d)

    @property
    def bounces(self) -> bool:
        return bool(self.com_bottom_coeffs or self.com_top_coeffs or self.trough_force is not None)


# The authors' CoM height ranges (cassie-facts.md, "The authors' gait library"): 0.84–0.92 m at
# 0 m/s, 0.82–0.90 at 1.0, 0.80–0.85 at 2.0; the polynomials through those three points: bottom
# 0.84 − 0.02 v, top 0.92 − 0.005 v − 0.015 v². Their per-foot force falls to ≈ 0 at mid single
# stance: at most 5 % of the body weight here.
BOUNCING = SpringMassParams(com_bottom_coeffs=(0.84, -0.02), com_top_coeffs=(0.92, -0.005, -0.015),
                            trough_force=0.05)


def com_height_targets(v: float, p: SpringMassParams) -> tuple[float | None, float | None]:
    """(CoM height at mid double support, at mid single stance) prescribed at speed v, or None."""
    poly = lambda c: float(sum(a * v ** i for i, a in enumerate(c))) if c else None  # noqa: E731
    return poly(p.com_bottom_coeffs), poly(p.com_top_coeffs)


def gait_timing(v: float, p: SpringMassParams) -> tuple[float, float]:
    """(period T in s, double-support fraction D of the cycle) at speed v (m/s)."""
    c0, c1, c2 = p.period_coeffs
    d0, d1 = p.double_support_coeffs
    return c0 + c1 * v + c2 * v * v, d0 + d1 * v


# --- numpy dynamics (resampling and checks) -----------------------------------------
def leg_force(pos: np.ndarray, foot: np.ndarray, u: float, p: SpringMassParams) -> np.ndarray:
    """Force of one leg on the mass (= the ground reaction force on that foot), N."""
    d = pos - foot
    length = np.linalg.norm(d)
    return p.stiffness * (p.rest_length + u - length) * d / length


def _rhs(x: np.ndarray, rate: np.ndarray, feet: np.ndarray, stance: tuple[bool, bool],
         p: SpringMassParams) -> np.ndarray:
    """State x = [p (3), v (3), u_right, u_left]; rate = [u̇_right, u̇_left]."""
    acc = np.array([0.0, 0.0, -p.gravity])
    for leg in (0, 1):
        if stance[leg]:
            acc = acc + leg_force(x[:3], feet[leg], x[6 + leg], p) / p.mass
    return np.concatenate([x[3:6], acc, rate])


@dataclass
class Gait:
    """One optimized gait: the half cycle [0, 0.5) at the shooting nodes.

    ``state`` (N+1, 8): CoM position (x, y, z), velocity, u_right, u_left; ``rate``
    (N, 2): actuator rates per interval; ``feet`` (2, 3): right foothold (stance all
    half cycle; touched down at phase −D/2) and left foothold (touchdown at
    0.5 − D/2). CoM x = 0 at phase 0. Legs in this half: row 0 = right, 1 = left.
    """

    speed: float
    period: float
    ds_fraction: float
    t: np.ndarray
    state: np.ndarray
    rate: np.ndarray
    feet: np.ndarray
    cost: float
    success: bool
    params: SpringMassParams = field(repr=False, default_factory=SpringMassParams)

    @property
    def t_touchdown(self) -> float:
        """Time of the left touchdown within the half cycle (s)."""
        return (0.5 - self.ds_fraction / 2) * self.period

    @property
    def step_length(self) -> float:
        return self.speed * self.period / 2

    def _half_state(self, t: float, substeps: int = 8):
        """State and stance flags (right, left) at time t in [0, T/2] of the half cycle."""
        n1 = self.params.n_single
        k = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2))
        x = self.state[k].copy()
        h = (t - self.t[k]) / substeps
        stance = (True, k >= n1)
        for _ in range(substeps if h > 0 else 0):
            r = self.rate[k]
            k1 = _rhs(x, r, self.feet, stance, self.params)
            k2 = _rhs(x + h / 2 * k1, r, self.feet, stance, self.params)
            k3 = _rhs(x + h / 2 * k2, r, self.feet, stance, self.params)
            k4 = _rhs(x + h * k3, r, self.feet, stance, self.params)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        left_stance = t >= self.t_touchdown - 1e-12
        return x, (True, bool(left_stance))

    def sample(self, phase: float) -> dict:
        """CoM state, leg forces and footholds at a cycle phase in [0, 1).

        Returns world-frame quantities with the CoM at x = 0 at phase 0: ``com``,
        ``com_vel`` (3,), ``force`` (2, 3) GRF per leg (left row 0, N), ``stance``
        (2,) bool, ``foothold`` (2, 3) the current/last stance position of each foot
        (for a swing foot: where it lifted off), ``next_foothold`` (2, 3) where each
        foot touches down next.
        """
        phase = float(phase) % 1.0
        half, tau = (0, phase) if phase < 0.5 else (1, phase - 0.5)
        t = min(tau * self.period, self.period / 2)
        x, (_, st_l) = self._half_state(t)
        f_r, f_l = self.feet
        forces_half = np.zeros((2, 3))  # rows: right, left (this half's labels)
        forces_half[0] = leg_force(x[:3], f_r, x[6], self.params)
        if st_l:
            forces_half[1] = leg_force(x[:3], f_l, x[7], self.params)
        step = np.array([self.step_length, 0.0, 0.0])
        # footholds (this half's labels, world): the previous left foothold is one stride back
        last = np.array([f_r, f_l - 2 * step if not st_l else f_l])
        nxt = np.array([f_r + 2 * step, f_l])
        com, vel = x[:3].copy(), x[3:6].copy()
        stance = np.array([True, st_l])
        if half == 0:  # right = this half's leg 0; output order left, right
            return dict(com=com, com_vel=vel, force=forces_half[::-1].copy(),
                        stance=stance[::-1].copy(), foothold=last[::-1].copy(),
                        next_foothold=nxt[::-1].copy(), u=x[6:8][::-1].copy())
        mir = np.array([1.0, -1.0, 1.0])
        com = com * mir + step
        vel = vel * mir
        return dict(com=com, com_vel=vel, force=forces_half * mir, stance=stance,
                    foothold=last * mir + step, next_foothold=nxt * mir + step, u=x[6:8].copy())


# --- the optimizer -----------------------------------------------------------------
class GaitOptimizer:
    """Builds the half-cycle NLP once (speed, period, D as parameters) and solves it."""

    def __init__(self, params: SpringMassParams = SpringMassParams(), ipopt_options: dict | None = None):
        import casadi as ca

        self.ca, self.p = ca, params
        p = params
        n1, n2 = p.n_single, p.n_double
        N = n1 + n2
        opti = ca.Opti()
        X = opti.variable(8, N + 1)
        U = opti.variable(2, N)
        xf = opti.variable()  # right foothold x (CoM at x = 0 at phase 0)
        v, T, D = opti.parameter(), opti.parameter(), opti.parameter()
        t_td = (0.5 - D / 2) * T
        dts = [t_td / n1] * n1 + [(T / 2 - t_td) / n2] * n2
        f_r = ca.vertcat(xf, -p.half_width, 0)
        f_l = ca.vertcat(xf + v * T / 2, p.half_width, 0)
        mg = p.mass * p.gravity

        def force(x, f, u):
            d = x[0:3] - f
            length = ca.sqrt(ca.sumsqr(d))
            F = p.stiffness * (p.rest_length + u - length)
            return F, F * d / length

        def rhs(x, r, ds):
            _, g_r = force(x, f_r, x[6])
            acc = g_r / p.mass - ca.vertcat(0, 0, p.gravity)
            if ds:
                _, g_l = force(x, f_l, x[7])
                acc = acc + g_l / p.mass
            return ca.vertcat(x[3:6], acc, r)

        cost = 0
        for i in range(N):
            ds, dt, x, r = i >= n1, dts[i], X[:, i], U[:, i]
            k1 = rhs(x, r, ds)
            k2 = rhs(x + dt / 2 * k1, r, ds)
            k3 = rhs(x + dt / 2 * k2, r, ds)
            k4 = rhs(x + dt * k3, r, ds)
            opti.subject_to(X[:, i + 1] == x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
            legs = [(0, f_r)] + ([(1, f_l)] if ds else [])
            for leg, f in legs:
                Fa, _ = force(x, f, x[6 + leg])
                Fb, _ = force(X[:, i + 1], f, X[6 + leg, i + 1])
                cost += dt * (p.power_weight * ((Fa + Fb) / (2 * mg) * r[leg]) ** 2
                              + p.rate_weight * r[leg] ** 2
                              + p.length_weight * (x[6 + leg] ** 2 + X[6 + leg, i + 1] ** 2) / 2)
            if not ds:
                opti.subject_to(r[1] == 0)  # the swing leg's actuator state is held
        mu2 = p.friction ** 2
        for i in range(N + 1):
            x = X[:, i]
            legs = [(0, f_r)] + ([(1, f_l)] if i >= n1 else [])
            for leg, f in legs:
                F, _ = force(x, f, x[6 + leg])
                opti.subject_to(F >= 0)
                opti.subject_to(ca.sumsqr(x[0:3] - f) <= p.max_leg_length ** 2)
                opti.subject_to((x[0] - f[0]) ** 2 + (x[1] - f[1]) ** 2 <= mu2 * x[2] ** 2)
        opti.subject_to(force(X[:, n1], f_l, X[7, n1])[0] == 0)  # left touchdown at rest length
        opti.subject_to(force(X[:, N], f_r, X[6, N])[0] == 0)  # right lift-off at rest length
        x0, xN = X[:, 0], X[:, N]
        opti.subject_to(x0[0] == 0)
        opti.subject_to(xN[0] == v * T / 2)
        mirror = [(1, -1), (2, 1), (3, 1), (4, -1), (5, 1)]
        for j, s in mirror:
            opti.subject_to(xN[j] == s * x0[j])
        opti.subject_to(xN[7] == x0[6])  # left actuator at 0.5 = right actuator at 0
        if p.time_symmetric:
            if n1 % 2 or n2 % 2:
                raise ValueError("time_symmetric needs even n_single and n_double")
            xm, xd = X[:, n1 // 2], X[:, n1 + n2 // 2]
            opti.subject_to(xm[0] == f_r[0])  # mid single stance: CoM over the foot
            opti.subject_to(xm[4] == 0)
            opti.subject_to(xm[5] == 0)
            opti.subject_to(xd[0] == (f_r[0] + f_l[0]) / 2)  # mid double support
            opti.subject_to(xd[1] == 0)
            opti.subject_to(xd[5] == 0)
            opti.subject_to(xd[6] == xd[7])
        z_bottom, z_top = opti.parameter(), opti.parameter()  # the bouncing library's CoM excursion
        if p.bounces:
            if not p.time_symmetric:
                raise ValueError("the prescribed bounce needs time_symmetric (its extremes are the mid nodes)")
            if p.com_bottom_coeffs:
                opti.subject_to(X[2, n1 + n2 // 2] == z_bottom)
                opti.subject_to(X[2, :] >= z_bottom)
            if p.com_top_coeffs:
                opti.subject_to(X[2, n1 // 2] == z_top)
                opti.subject_to(X[2, :] <= z_top)
            if p.trough_force is not None:
                opti.subject_to(force(X[:, n1 // 2], f_r, X[6, n1 // 2])[0] <= p.trough_force * mg)
        opti.subject_to(opti.bounded(-p.actuator_range, X[6:8, :], p.actuator_range))
        opti.subject_to(X[2, :] >= 0.3)
        opti.minimize(cost)
        opts = {"print_level": 0, "max_iter": 3000, "tol": 1e-9, "acceptable_tol": 1e-7}
        opts.update(ipopt_options or {})
        opti.solver("ipopt", {"print_time": False}, opts)
        self.opti, self.X, self.U, self.xf = opti, X, U, xf
        self.v, self.T, self.D, self.cost = v, T, D, cost
        self.z_bottom, self.z_top = z_bottom, z_top
        self.N = N

    def initial_guess(self, v: float, bounce: float = 0.0):
        """A straight-line CoM guess at the nominal height (optionally bouncing)."""
        p = self.p
        T, D = gait_timing(v, p)
        t = self._times(T, D)
        X = np.zeros((8, self.N + 1))
        X[0] = v * t
        X[2] = np.sqrt(p.rest_length ** 2 - p.half_width ** 2) - 0.05 \
            + bounce * np.cos(4 * np.pi * (t / T - (0.25 - D / 4)))
        X[3] = v
        return X, np.zeros((2, self.N)), v * (0.25 - D / 4) * T

    def _times(self, T, D):
        n1, n2 = self.p.n_single, self.p.n_double
        t_td = (0.5 - D / 2) * T
        return np.concatenate([np.linspace(0, t_td, n1 + 1)[:-1], np.linspace(t_td, T / 2, n2 + 1)])

    def solve(self, v: float, guess=None) -> Gait:
        """Optimize the gait at speed v; ``guess``: (X, U, xf) or a :class:`Gait` to warm-start."""
        T, D = gait_timing(v, self.p)
        if guess is None:
            guess = self.initial_guess(v)
        elif isinstance(guess, Gait):  # continuation from a neighbouring speed
            X = guess.state.T.copy()
            t_new = self._times(T, D)
            X[0] = X[0] - guess.speed * guess.t + v * t_new
            X[3] += v - guess.speed
            xf0 = guess.feet[0, 0] + (v - guess.speed) * (0.25 - D / 4) * T
            guess = (X, guess.rate.T.copy(), xf0)
        opti = self.opti
        opti.set_value(self.v, v)
        opti.set_value(self.T, T)
        opti.set_value(self.D, D)
        zb, zt = com_height_targets(v, self.p)
        opti.set_value(self.z_bottom, 0.0 if zb is None else zb)
        opti.set_value(self.z_top, 0.0 if zt is None else zt)
        opti.set_initial(self.X, guess[0])
        opti.set_initial(self.U, guess[1])
        opti.set_initial(self.xf, guess[2])
        try:
            sol, ok = opti.solve(), True
        except RuntimeError:
            sol, ok = opti.debug, False
        Xs, Us, xf = sol.value(self.X), sol.value(self.U), float(sol.value(self.xf))
        feet = np.array([[xf, -self.p.half_width, 0.0], [xf + v * T / 2, self.p.half_width, 0.0]])
        return Gait(speed=float(v), period=float(T), ds_fraction=float(D), t=self._times(T, D),
                    state=Xs.T.copy(), rate=np.atleast_2d(Us).T.copy(), feet=feet,
                    cost=float(sol.value(self.cost)), success=ok, params=self.p)


def simulate_cycle(g: Gait, rtol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """Integrate one full gait cycle with an adaptive ODE solver (scipy, independent of
    the optimizer's RK4) from the optimized state at phase 0.

    Returns (start, end): the CoM state [p, v] at phase 0 and after one period, the
    end shifted back by one stride v·T. The second half cycle is the mirror image
    (legs swapped, y → −y) of the first, so it is integrated from the mirrored
    half-cycle state with the same actuator trajectory. Periodic gait ⇔ start ≈ end.
    """
    from scipy.integrate import solve_ivp

    p = g.params
    t_nodes, u_nodes = g.t, g.state[:, 6:8]
    t_td = g.t_touchdown

    def rhs(t, y):
        u = np.array([np.interp(t, t_nodes, u_nodes[:, 0]), np.interp(t, t_nodes, u_nodes[:, 1])])
        acc = np.array([0.0, 0.0, -p.gravity]) + leg_force(y[:3], g.feet[0], u[0], p) / p.mass
        if t >= t_td:
            acc = acc + leg_force(y[:3], g.feet[1], u[1], p) / p.mass
        return np.concatenate([y[3:], acc])

    def half(y0):
        y = y0
        for a, b in ((0.0, t_td), (t_td, g.period / 2)):  # split at the touchdown event
            y = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=rtol, atol=1e-12).y[:, -1]
        return y

    step = g.step_length
    mirror = np.array([1, -1, 1, 1, -1, 1.0])
    start = g.state[0, :6].copy()
    y = half(start)
    y = y * mirror - np.array([step, 0, 0, 0, 0, 0])  # relabel: second half starts like the first
    y = half(y)
    end = y * mirror - np.array([step, 0, 0, 0, 0, 0])
    return start, end
