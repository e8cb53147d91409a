#!/usr/bin/env python3
"""Reference runs for the bench table: the computations of qavoid's benches, written in Python with
NumPy and with JAX and timed on one core of the same machine, so that results/bench/README.md can
state qavoid's throughput as a ratio against them (issue #16, "Benches and the committed table").

This is not part of the test suite and nothing in qavoid runs it. It needs Python ≥ 3.11 (for
`tomllib`), NumPy, and JAX with its CPU backend; without NumPy it has nothing to measure and exits
with a message, and without JAX it skips the JAX parts with a message and measures the rest.

    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install numpy "jax[cpu]"
    /tmp/venv/bin/python benches/reference.py                  # writes results/bench/reference.json
    /tmp/venv/bin/python benches/reference.py --quick          # shorter timings (a smoke run)
    /tmp/venv/bin/python benches/reference.py --core 1 --out /tmp/ref.json
    /tmp/venv/bin/python benches/reference.py --validate DUMP  # compare with qavoid, time nothing

What it measures (each the median over repeats, in items per second):

1. **Batched forward pass** of the 7-18-7 and 3-10-3 networks at batch sizes 1, 64, 1024, 4096
   and 65536, as `benches/inference.rs` times `BatchMlp::forward_rows`: states as rows (n × inputs,
   uniform in [0, 1]), Q = σ(X·W1ᵀ + b1)·W2ᵀ + b2, sigmoid hidden layer, linear outputs
   (`src/agent/mlp.rs`), weights uniform in [−0.5, 0.5]. With NumPy (preallocated buffers and
   in-place ufuncs, one OpenBLAS thread) in f32 and f64, and with JAX (`jax.jit` on the XLA CPU
   backend, one thread, compile time excluded, `block_until_ready` on every call) in f32 and f64.
   In states/s.
2. **Online NN-Q training of one fig7 seed, the environment included**, as the criterion bench
   `fig7_seed/300_epochs_env_steps` runs `run_seed`: 300 Boltzmann training episodes (temperature
   1 → 0.02 exponentially over 200 epochs, eq. 1; the eq. 5 target and eq. 4 gradient step on every
   transition) and the greedy evaluations after epochs 0, 10, …, 300, on the fig7 arena read from
   experiments/fig7.toml. Written the way one writes it with NumPy: a Python loop over steps, with
   the network's products, the six-beam sonar (every beam against the walls and every obstacle at
   once) and the clearance checks as NumPy array operations, and the scalar kinematics in Python
   floats. Per step it does qavoid's arithmetic: 5 arc substeps with a clearance check each (and
   the path length), the sonar cones, θ_rt, the eq. 6 and 8 rewards, one forward pass to act, one
   for the bootstrap and one back-propagation. Its random numbers are NumPy's, not qavoid's
   ChaCha streams. In env-steps/s (training and evaluation steps, as the criterion bench counts).
3. **Opt-in, not in the committed run (`--lanes`): the same training in JAX lanes**, `vmap` over
   256 seeds, in f64, each lane running its own training episodes (reset on its own goal,
   collision or timeout, masks instead of branches; no greedy evaluations), both as `lax.scan`
   over blocks of steps and as one jitted step called per step; env-steps/s over all lanes. Not
   resolved: on this machine (jax/jaxlib 0.10.2) the step ran at about 2.5 ms for 256 lanes
   (≈ 100 k env-steps/s) when timed alone, but at about 65 ms (≈ 4 k env-steps/s) inside the
   timed loop, with the uniforms drawn inside the program (XLA fusing the threefry generator
   into its consumers) and, unexplained, also with them drawn outside; `lax.scan` was no faster
   (XLA's CPU thunk runtime and large loop bodies: jax-ml/jax#40150). Its numbers are therefore
   not a fair peer yet and are left out of reference.json unless asked for.

One core: the script pins itself to one CPU (`os.sched_setaffinity`, the last one by default,
`--core` to choose) and sets OMP/OpenBLAS/MKL threads to 1 and XLA's CPU flags to one thread
before NumPy and JAX are imported. It records the machine's load average before and after: the
committed run was taken on a shared 2-core machine at a load average of about 5 (other sessions
building and testing), which slows every number; compare ratios measured under like load.

**Validation against qavoid.** `--validate DUMP` compares the NumPy environment and learner of
part 2 with qavoid's own, from a JSON dump that a throwaway Rust program (not in the repository)
wrote with the library: `Env::new(plan.env)` of fig7, driven for 20,000 steps by a fixed action
sequence (drawn episodes and target-seeking ones, resetting after every goal, collision and
timeout), with an NN-Q learner (weights from a fixed seed) calling `q_values` and `update` on every
transition; and one whole fig7 seed (seed 1): its agent stream's initial weights and uniform draws,
and `train_seed`'s episode log and final weights. The script replays the same actions, and the
whole seed with the same weights and draws. Measured on this machine: over the 20,000 fixed
steps (172 episodes: 102 collisions, 27 goals, 43 timeouts) the largest |NumPy − qavoid| was
2.4e-14 for the sonar ranges, 4.7e-15 for the observations, 4.4e-16 for the pose, 1.8e-15 for
d_rt, 4.4e-15 for the Q-values and 9.8e-15 for the final weights; rewards, outcomes and the
terminated/truncated flags were equal at every step. The replayed seed gave the same length,
outcome and return (within 1e-9) in all 300 training episodes (229 goals, 65 collisions,
6 timeouts; 26,205 steps) and all 31 evaluations, and final weights within 7.1e-15.
"""

import argparse
import json
import math
import os
import platform
import re
import statistics
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHAPES = [(7, 18, 7), (3, 10, 3)]
BATCHES = [1, 64, 1024, 4096, 65536]


def pin_one_core(core):
    """Pins this process to `core` and makes every library run one thread; must run before NumPy
    and JAX are imported (they read these variables at import)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
        os.environ[var] = "1"
    os.environ["XLA_FLAGS"] = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    os.sched_setaffinity(0, {core})


def timed(fn, quick, min_time=None):
    """Median rate of `fn() -> items` over repeats: each repeat calls it enough times to last about
    `min_time` s (0.2, or 0.05 with --quick)."""
    min_time = min_time or (0.05 if quick else 0.2)
    fn()
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < min_time / 4:
        fn()
        calls += 1
    calls = max(1, int(4 * calls))
    rates = []
    for _ in range(3 if quick else 7):
        items, start = 0, time.perf_counter()
        for _ in range(calls):
            items += fn()
        rates.append(items / (time.perf_counter() - start))
    return statistics.median(rates)


# ---------------------------------------------------------------------------------------------
# 1. Batched forward pass.


def forward_numpy(np, quick):
    out = {}
    for dtype in ("float32", "float64"):
        for ni, nh, no in SHAPES:
            rng = np.random.default_rng(1)
            w1t = rng.uniform(-0.5, 0.5, (ni, nh)).astype(dtype)
            b1 = rng.uniform(-0.5, 0.5, nh).astype(dtype)
            w2t = rng.uniform(-0.5, 0.5, (nh, no)).astype(dtype)
            b2 = rng.uniform(-0.5, 0.5, no).astype(dtype)
            for n in BATCHES:
                x = np.random.default_rng(2).uniform(0.0, 1.0, (n, ni)).astype(dtype)
                h = np.empty((n, nh), dtype)
                q = np.empty((n, no), dtype)

                def run():
                    np.matmul(x, w1t, out=h)
                    np.add(h, b1, out=h)
                    np.negative(h, out=h)
                    np.exp(h, out=h)
                    np.add(h, 1.0, out=h)
                    np.reciprocal(h, out=h)
                    np.matmul(h, w2t, out=q)
                    np.add(q, b2, out=q)
                    return n

                out[f"numpy_{'f32' if dtype == 'float32' else 'f64'}/{ni}-{nh}-{no}/{n}"] = timed(run, quick)
                print(f"  numpy {dtype} {ni}-{nh}-{no} @ {n}: {fmt(out[list(out)[-1]])} states/s", flush=True)
    return out


def forward_jax(jax, quick):
    import numpy as np

    jnp = jax.numpy
    out = {}

    @jax.jit
    def fwd(x, w1t, b1, w2t, b2):
        return jax.nn.sigmoid(x @ w1t + b1) @ w2t + b2

    for dtype in ("float32", "float64"):
        for ni, nh, no in SHAPES:
            rng = np.random.default_rng(1)
            params = [
                jnp.asarray(rng.uniform(-0.5, 0.5, s).astype(dtype)) for s in ((ni, nh), (nh,), (nh, no), (no,))
            ]
            for n in BATCHES:
                x = jnp.asarray(np.random.default_rng(2).uniform(0.0, 1.0, (n, ni)).astype(dtype))
                fwd(x, *params).block_until_ready()  # compile for this shape, outside the timing

                def run():
                    fwd(x, *params).block_until_ready()
                    return n

                key = f"jax_{'f32' if dtype == 'float32' else 'f64'}/{ni}-{nh}-{no}/{n}"
                out[key] = timed(run, quick)
                print(f"  jax {dtype} {ni}-{nh}-{no} @ {n}: {fmt(out[key])} states/s", flush=True)
    return out


# ---------------------------------------------------------------------------------------------
# 2. The fig7 environment and the online NN-Q learner, per step with NumPy.


class Fig7:
    """The fig7 experiment's numbers, read from its TOML file (the plan's derived values as
    `experiment::spec` derives them: radians, half beam width, sonar on the robot's rim)."""

    def __init__(self, path):
        spec = tomllib.loads(Path(path).read_text())
        self.width, self.height = spec["arena"]["width"], spec["arena"]["height"]
        self.circles = [(o["center"][0], o["center"][1], o["radius"]) for o in spec["obstacles"] if o["shape"] == "circle"]
        self.rects = [(*o["min"], *o["max"]) for o in spec["obstacles"] if o["shape"] == "rect"]
        self.start = (*spec["start"]["position"], math.radians(spec["start"]["heading_deg"]))
        self.target = tuple(spec["target"]["position"])
        self.goal_radius = spec["target"]["radius"]
        r = spec["robot"]
        self.radius, self.wheel_base, self.speed = r["radius"], r["wheel_base"], r["speed"]
        self.control_step, self.substeps, self.max_steps = r["control_step"], r["substeps"], r["max_steps"]
        s = spec["sonar"]
        self.beams = [math.radians(h) for h in s["headings_deg"]]
        self.half_width = math.radians(s["beam_width_deg"] / 2.0)
        self.min_range, self.max_range = s["min_range"], s["max_range"]
        self.turns = [math.radians(t) for t in spec["actions"]["turns_deg"]]
        self.reward = spec["reward"]
        lr = spec["learner"]
        assert lr["kind"] == "nn" and lr["activation"] == "sigmoid" and lr["inputs"] == ["sonar", "theta_rt"]
        self.hidden, self.lr, self.gamma, self.init_range = lr["hidden"], lr["learning_rate"], lr["gamma"], lr["init_range"]
        e = spec["exploration"]
        assert e["kind"] == "boltzmann" and e["schedule"] == "exponential"
        self.t_start, self.t_end, self.t_epochs = e["start"], e["end"], e["decay_epochs"]
        self.epochs, self.eval_every = spec["run"]["epochs"], spec["run"]["eval_every"]

    def temperature(self, epoch):
        """The exponential schedule at (0-based) `epoch`."""
        f = 1.0 if self.t_epochs == 0 else min(epoch / self.t_epochs, 1.0)
        return self.t_start * (self.t_end / self.t_start) ** f

    def eval_epochs(self):
        v = list(range(0, self.epochs + 1, self.eval_every))
        return v if v[-1] == self.epochs else v + [self.epochs]


TAU = 2.0 * math.pi


def wrap_angle(a):
    """Into (−π, π], as `sim::geometry::wrap_angle` (Python's % on floats is rem_euclid)."""
    w = a % TAU
    return w - TAU if w > math.pi else w


class NumpyEnv:
    """`sim::env::Env` for the fig7 layout (static obstacles, no movers), stepped one control step
    at a time; the sonar and clearances are NumPy array operations over beams and shapes."""

    def __init__(self, np, cfg):
        self.np, self.cfg = np, cfg
        c = cfg
        # Shapes as arrays: circle centres (n, 2, 1) and radii (n, 1); box corners (n, 2, 1).
        self.cc = np.array([[[o[0]], [o[1]]] for o in c.circles])
        self.cr = np.array([[o[2]] for o in c.circles])
        self.lo = np.array([[[o[0]], [o[1]]] for o in c.rects])
        self.hi = np.array([[[o[2]], [o[3]]] for o in c.rects])
        # Beam axes in the robot frame (2, beams); the rotations by ± the half width (edge, 2, 2).
        self.beam = np.array([[math.cos(b) for b in c.beams], [math.sin(b) for b in c.beams]])
        self.ch, self.sh = math.cos(c.half_width), math.sin(c.half_width)
        self.halves = np.array([[[self.ch, -self.sh], [self.sh, self.ch]], [[self.ch, self.sh], [-self.sh, self.ch]]])
        # The walls x = W, x = 0, y = H, y = 0, each by its outward normal: p is off − normal·p
        # from it.
        self.wall_off = np.array([[c.width], [0.0], [c.height], [0.0]])
        self.wall_normal = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        self.wall_inward = -self.wall_normal
        self.h = c.control_step / c.substeps
        self.reset()

    def reset(self):
        c = self.cfg
        self.x, self.y, self.heading = c.start
        self.steps, self.time, self.path_length = 0, 0.0, 0.0
        self.min_clearance = max(self.surface_clearance(self.x, self.y), 0.0)
        self.sonar = self.read_sonar()

    def surface_clearance(self, x, y):
        """`Env::surface_clearance`: the nearest wall or obstacle surface, minus the robot's radius."""
        np, c = self.np, self.cfg
        p = np.array([[x], [y]])
        arena = max(min(x, c.width - x, y, c.height - y), 0.0)
        m = p - self.cc
        circles = np.maximum(np.sqrt((m * m).sum(axis=1)) - self.cr, 0.0).min()
        v = p - np.minimum(np.maximum(p, self.lo), self.hi)
        boxes = np.sqrt((v * v).sum(axis=1)).min()
        return min(arena, circles, boxes) - c.radius

    def read_sonar(self):
        """`Sonar::read`: each beam's cone against the walls and every shape, nearest hit clamped to
        [min_range, max_range]. Arrays: beams along the last axis, x and y before it, then the
        cone's two edge rays, and walls or shapes first."""
        np, c = self.np, self.cfg
        fx, fy = math.cos(self.heading), math.sin(self.heading)
        a = np.array([[fx, -fy], [fy, fx]]) @ self.beam  # beam axes (2, beams)
        p = np.array([[self.x], [self.y]]) + a * c.radius  # apexes, on the rim
        e = self.halves @ a  # edge directions (edge, 2, beams)
        # Walls: the perpendicular foot when it lies in the cone, else the nearer edge ray that
        # heads toward the wall.
        dist = self.wall_off + self.wall_inward @ p  # (wall, beams)
        along = self.wall_normal @ e  # (edge, wall, beams)
        edge = np.where(along > 0.0, dist / along, np.inf).min(axis=0)
        walls = np.where(self.wall_normal @ a >= self.ch, dist, edge).min(axis=0)
        walls[dist.min(axis=0) <= 0.0] = 0.0  # apex on or beyond a wall
        # Circles: the closest point when it lies in the cone, else the edge rays (ray_circle).
        m = p - self.cc  # (circle, 2, beams)
        mm = (m * m).sum(axis=1)
        n = np.sqrt(mm)
        v = self.cc + m * (self.cr / n)[:, None] - p
        d = np.sqrt((v * v).sum(axis=1))
        b = (m[:, None] * e).sum(axis=2)  # (circle, edge, beams)
        disc = b * b - (mm - self.cr * self.cr)[:, None]
        ray = np.where((b <= 0.0) & (disc >= 0.0), -b - np.sqrt(disc), np.inf).min(axis=1)
        circles = np.where(n <= self.cr, 0.0, np.where((v * a).sum(axis=1) >= d * self.ch, d, ray))
        # Boxes: the clamped point when it lies in the cone, else the edge rays (slab test; a zero
        # direction component gives infinite slab bounds, as ray_rect's special case does).
        v = np.minimum(np.maximum(p, self.lo), self.hi) - p  # (box, 2, beams)
        d = np.sqrt((v * v).sum(axis=1))
        inv = 1.0 / e
        t_lo, t_hi = (self.lo - p)[:, None] * inv, (self.hi - p)[:, None] * inv  # (box, edge, 2, beams)
        t0 = np.maximum(np.minimum(t_lo, t_hi).max(axis=2), 0.0)
        t1 = np.maximum(t_lo, t_hi).min(axis=2)
        ray = np.where(t0 <= t1, t0, np.inf).min(axis=1)
        boxes = np.where(d == 0.0, 0.0, np.where((v * a).sum(axis=1) >= d * self.ch, d, ray))
        best = np.minimum(walls, np.minimum(circles.min(axis=0), boxes.min(axis=0)))
        return np.minimum(np.maximum(np.minimum(best, c.max_range), c.min_range), c.max_range)

    def d_rt(self):
        return math.hypot(self.cfg.target[0] - self.x, self.cfg.target[1] - self.y)

    def theta_rt(self):
        t = self.cfg.target
        return wrap_angle(math.atan2(t[1] - self.y, t[0] - self.x) - self.heading)

    def observe(self):
        """The 7 inputs: sonar / max range, θ_rt / π."""
        return self.np.append(self.sonar / self.cfg.max_range, self.theta_rt() / math.pi)

    def static_distance(self):
        return min(self.cfg.reward["static_sense_range"], float(self.sonar.min()))

    def step(self, action):
        """`Env::step_turn` for one control step; returns (reward, terminated, truncated, outcome)."""
        c, rw = self.cfg, self.cfg.reward
        omega = c.turns[action] / c.control_step
        vl, vr = c.speed - omega * c.wheel_base / 2.0, c.speed + omega * c.wheel_base / 2.0
        d_prev, s_prev = self.d_rt(), self.static_distance()
        # ArcStep: the substep's rotation precomputed, the facing rotated per substep.
        h = self.h
        v, w = 0.5 * (vr + vl), (vr - vl) / c.wheel_base
        dth = w * h
        straight = abs(dth) < 1e-9
        ang = 0.5 * dth if straight else dth
        cs, sn = math.cos(ang), math.sin(ang)
        fx, fy = math.cos(self.heading), math.sin(self.heading)
        collided = reached = False
        for _ in range(c.substeps):
            nx, ny = fx * cs - fy * sn, fx * sn + fy * cs
            if straight:
                dx, dy = nx * (v * h), ny * (v * h)
                nx, ny = nx * cs - ny * sn, nx * sn + ny * cs
            else:
                r = v / w
                dx, dy = r * (ny - fy), -r * (nx - fx)
            fx, fy = nx, ny
            self.path_length += math.hypot(dx, dy)
            self.x, self.y = self.x + dx, self.y + dy
            self.heading = wrap_angle(self.heading + dth)
            self.time += h
            gap = self.surface_clearance(self.x, self.y)
            self.min_clearance = min(self.min_clearance, max(gap, 0.0))
            if gap <= 0.0:
                collided = True
                break
            if self.d_rt() <= c.goal_radius:
                reached = True
                break
        self.steps += 1
        self.sonar = self.read_sonar()

        def three_way(prev, now, band, closer, farther):
            return closer if now < prev - band else farther if now > prev + band else 0.0

        rt = three_way(d_prev, self.d_rt(), rw["target_dead_band"], rw["target_closer"], rw["target_farther"])
        s_now = self.static_distance()
        rs = rw["static_collision"] if collided else three_way(s_prev, s_now, rw["static_dead_band"], rw["static_closer"], rw["static_farther"])
        reward = rt + 0.0 + rs + (rw["goal"] if reached else 0.0)  # eq. 6 + eq. 7 (no mover) + eq. 8
        terminated = collided or reached
        truncated = not terminated and self.steps >= c.max_steps
        outcome = "collision" if collided else "goal" if reached else "timeout" if truncated else None
        return reward, terminated, truncated, outcome


class NumpyNnQ:
    """`agent::nnq::NnQ` online (the paper's): an MLP with a sigmoid hidden layer and linear outputs,
    eq. 5's target bootstrapped from itself, eq. 4 as one back-propagated gradient step."""

    def __init__(self, np, cfg, w1, b1, w2, b2):
        self.np, self.lr, self.gamma = np, cfg.lr, cfg.gamma
        self.w1, self.b1, self.w2, self.b2 = (np.array(a, dtype=np.float64) for a in (w1, b1, w2, b2))

    @classmethod
    def random(cls, np, cfg, rng, inputs=7, outputs=7):
        u = lambda *s: rng.uniform(-cfg.init_range, cfg.init_range, s)
        return cls(np, cfg, u(cfg.hidden, inputs), u(cfg.hidden), u(outputs, cfg.hidden), u(outputs))

    def forward(self, s):
        np = self.np
        h = 1.0 / (1.0 + np.exp(-(self.w1 @ s + self.b1)))
        return h, self.w2 @ h + self.b2

    def update(self, s, h, q, a, reward, s2, terminated):
        """eq. 5 then eq. 4 on Q(s, a), from the forward pass (h, q) the action was chosen on."""
        target = reward if terminated else reward + self.gamma * self.forward(s2)[1].max()
        step = self.lr * (target - q[a])
        delta = step * self.w2[a] * (h * (1.0 - h))  # the output weights before their own step
        self.w2[a] += step * h
        self.w1 += self.np.outer(delta, s)
        self.b1 += delta
        self.b2[a] += step


def boltzmann_sample(np, q, temperature, u):
    """eq. 1 with log-sum-exp, then one uniform draw `u` against the cumulative probabilities."""
    p = np.exp((q - q.max()) / temperature)
    p /= p.sum()
    i = int(np.searchsorted(np.cumsum(p), u, side="right"))
    return i if i < len(p) else int(np.flatnonzero(p > 0.0)[-1])


def episode(np, env, agent, temperature=None, draw=None):
    """One episode from the start (`experiment::run::episode`): with a temperature, Boltzmann
    actions (one uniform from `draw()` each) and an update per transition; without, greedy."""
    env.reset()
    s = env.observe()
    ret = 0.0
    while True:
        h, q = agent.forward(s)
        a = int(q.argmax()) if temperature is None else boltzmann_sample(np, q, temperature, draw())
        reward, terminated, truncated, outcome = env.step(a)
        s2 = env.observe()
        ret += reward
        if temperature is not None:
            agent.update(s, h, q, a, reward, s2, terminated)
        if outcome is not None:
            return env.steps, ret, outcome
        s = s2


def run_seed(np, cfg, agent, draw, epochs=None):
    """`experiment::run::run_seed` for fig7: an evaluation at epoch 0, then each training episode,
    and a greedy evaluation on the cadence. Returns (training episodes, evaluations)."""
    env = NumpyEnv(np, cfg)
    epochs = epochs or cfg.epochs
    evals = set(e for e in cfg.eval_epochs() if e <= epochs) | {epochs}
    train, ev = [], [(0, episode(np, env, agent))]
    for epoch in range(1, epochs + 1):
        train.append(episode(np, env, agent, cfg.temperature(epoch - 1), draw))
        if epoch in evals:
            ev.append((epoch, episode(np, env, agent)))
    return train, ev


def train_numpy(np, cfg, quick):
    """Whole fig7 seeds with NumPy's generator; env-steps/s (training and evaluation steps)."""
    np.seterr(divide="ignore", invalid="ignore", over="ignore")
    epochs = 40 if quick else cfg.epochs
    rates, steps = [], []
    for seed in range(2 if quick else 3):
        rng = np.random.default_rng(100 + seed)
        agent = NumpyNnQ.random(np, cfg, rng)
        start = time.perf_counter()
        train, ev = run_seed(np, cfg, agent, rng.random, epochs)
        elapsed = time.perf_counter() - start
        n = sum(t[0] for t in train) + sum(e[1][0] for e in ev)
        rates.append(n / elapsed)
        steps.append(n)
        goals = sum(t[2] == "goal" for t in train[-50:])
        print(f"  numpy seed {seed}: {n} env steps in {elapsed:.1f} s = {fmt(n / elapsed)} steps/s "
              f"(goals in the last 50 training episodes: {goals})", flush=True)
    return {"numpy_loop/fig7_seed_env_steps": statistics.median(rates)}, {"epochs": epochs, "env_steps": steps}


# ---------------------------------------------------------------------------------------------
# 3. The same training in JAX lanes: vmap over seeds, lax.scan over steps.


def train_jax(jax, cfg, quick, lanes=256):
    """`lanes` fig7 seeds trained at once in f64; env-steps/s over all lanes. Each lane runs its
    own training episodes (Boltzmann, eq. 4–5 updates) and resets on its own; no evaluations."""
    jnp, lax = jax.numpy, jax.lax
    c, rw = cfg, cfg.reward
    circ = jnp.array(c.circles)  # (nc, 3)
    rect = jnp.array(c.rects)  # (nr, 4)
    bc = jnp.array([math.cos(b) for b in c.beams])
    bs = jnp.array([math.sin(b) for b in c.beams])
    ch, sh = math.cos(c.half_width), math.sin(c.half_width)
    turns = jnp.array(c.turns)
    h_sub = c.control_step / c.substeps
    tx, ty = c.target
    inf = jnp.inf

    def wrap(a):
        w = jnp.mod(a, TAU)
        return jnp.where(w > math.pi, w - TAU, w)

    def clearance(x, y):
        arena = jnp.maximum(jnp.minimum(jnp.minimum(x, c.width - x), jnp.minimum(y, c.height - y)), 0.0)
        ci = jnp.maximum(jnp.hypot(x - circ[:, 0], y - circ[:, 1]) - circ[:, 2], 0.0).min()
        re = jnp.hypot(x - jnp.clip(x, rect[:, 0], rect[:, 2]), y - jnp.clip(y, rect[:, 1], rect[:, 3])).min()
        return jnp.minimum(arena, jnp.minimum(ci, re)) - c.radius

    def sonar(x, y, heading):
        fx, fy = jnp.cos(heading), jnp.sin(heading)
        ax, ay = fx * bc - fy * bs, fx * bs + fy * bc
        px, py = x + ax * c.radius, y + ay * c.radius
        edges = ((ax * ch - ay * sh, ax * sh + ay * ch), (ax * ch + ay * sh, -ax * sh + ay * ch))
        dist = jnp.stack([c.width - px, px, c.height - py, py])
        hit = jnp.full_like(dist, inf)
        for ex, ey in edges:
            along = jnp.stack([ex, -ex, ey, -ey])
            hit = jnp.minimum(hit, jnp.where(along > 0.0, dist / jnp.where(along > 0.0, along, 1.0), inf))
        best = jnp.where(jnp.stack([ax, -ax, ay, -ay]) >= ch, dist, hit).min(axis=0)
        best = jnp.where(dist.min(axis=0) <= 0.0, 0.0, best)
        cx, cy, cr = circ[:, 0:1], circ[:, 1:2], circ[:, 2:3]
        mx, my = px - cx, py - cy
        n = jnp.hypot(mx, my)
        vx, vy = cx + mx * (cr / n) - px, cy + my * (cr / n) - py
        d = jnp.hypot(vx, vy)
        cc = mx * mx + my * my - cr * cr
        ray = jnp.full_like(d, inf)
        for ex, ey in edges:
            b = mx * ex + my * ey
            disc = b * b - cc
            t = jnp.where((b <= 0.0) & (disc >= 0.0), -b - jnp.sqrt(jnp.maximum(disc, 0.0)), inf)
            ray = jnp.minimum(ray, jnp.where(cc <= 0.0, 0.0, t))
        cd = jnp.where(n <= cr, 0.0, jnp.where(vx * ax + vy * ay >= d * ch, d, ray)).min(axis=0)
        x0, y0, x1, y1 = rect[:, 0:1], rect[:, 1:2], rect[:, 2:3], rect[:, 3:4]
        vx, vy = jnp.clip(px, x0, x1) - px, jnp.clip(py, y0, y1) - py
        d = jnp.hypot(vx, vy)
        ray = jnp.full_like(d, inf)
        for ex, ey in edges:
            t0, t1, ok = jnp.zeros_like(d), jnp.full_like(d, inf), jnp.ones(d.shape, bool)
            for o, e, lo, hi in ((px, ex, x0, x1), (py, ey, y0, y1)):
                zero = e == 0.0
                inv = 1.0 / jnp.where(zero, 1.0, e)
                a, bb = (lo - o) * inv, (hi - o) * inv
                a, bb = jnp.minimum(a, bb), jnp.maximum(a, bb)
                t0 = jnp.where(zero, t0, jnp.maximum(t0, a))
                t1 = jnp.where(zero, t1, jnp.minimum(t1, bb))
                ok = ok & jnp.where(zero, (o >= lo) & (o <= hi), t0 <= t1)
            ray = jnp.minimum(ray, jnp.where(ok, t0, inf))
        rd = jnp.where(d == 0.0, 0.0, jnp.where(vx * ax + vy * ay >= d * ch, d, ray)).min(axis=0)
        best = jnp.minimum(best, jnp.minimum(cd, rd))
        return jnp.clip(jnp.minimum(best, c.max_range), c.min_range, c.max_range)

    def d_rt(x, y):
        return jnp.hypot(tx - x, ty - y)

    def observe(x, y, heading, son):
        return jnp.append(son / c.max_range, wrap(jnp.arctan2(ty - y, tx - x) - heading) / math.pi)

    def three_way(prev, now, band, closer, farther):
        return jnp.where(now < prev - band, closer, jnp.where(now > prev + band, farther, 0.0))

    # Products as broadcast multiply-and-sum: under vmap a matrix-vector `@` becomes a batched
    # dot that XLA's CPU backend runs lane by lane (measured 10× slower here).
    def forward(p, s):
        h = jax.nn.sigmoid((p["w1"] * s).sum(axis=1) + p["b1"])
        return h, (p["w2"] * h).sum(axis=1) + p["b2"]

    x0, y0, th0 = c.start
    son0 = sonar(x0, y0, th0)

    def lane_step(st, u):
        p, s = st["p"], st["s"]
        hid, q = forward(p, s)
        temp = c.t_start * (c.t_end / c.t_start) ** jnp.minimum(st["epoch"] / c.t_epochs, 1.0)
        prob = jnp.exp((q - q.max()) / temp)
        cum = jnp.cumsum(prob / prob.sum())
        a = jnp.minimum(jnp.sum(cum <= u), len(c.turns) - 1)
        hot = jnp.arange(len(c.turns)) == a  # a as a one-hot mask (no gather or scatter per lane)
        # The control step: 5 substeps, frozen once the lane collides or reaches the goal.
        omega = jnp.where(hot, turns, 0.0).sum() / c.control_step
        vl, vr = c.speed - omega * c.wheel_base / 2.0, c.speed + omega * c.wheel_base / 2.0
        v, w = 0.5 * (vr + vl), (vr - vl) / c.wheel_base
        dth = w * h_sub
        straight = jnp.abs(dth) < 1e-9
        ang = jnp.where(straight, 0.5 * dth, dth)
        cs, sn = jnp.cos(ang), jnp.sin(ang)
        x, y, heading = st["x"], st["y"], st["heading"]
        d_prev = d_rt(x, y)
        s_prev = jnp.minimum(rw["static_sense_range"], st["sonar"].min())
        fx, fy = jnp.cos(heading), jnp.sin(heading)
        collided = reached = jnp.bool_(False)
        for _ in range(c.substeps):
            live = ~(collided | reached)
            nx, ny = fx * cs - fy * sn, fx * sn + fy * cs
            r = v / jnp.where(straight, 1.0, w)
            dx = jnp.where(straight, nx * (v * h_sub), r * (ny - fy))
            dy = jnp.where(straight, ny * (v * h_sub), -r * (nx - fx))
            nx2 = jnp.where(straight, nx * cs - ny * sn, nx)
            ny2 = jnp.where(straight, nx * sn + ny * cs, ny)
            fx, fy = jnp.where(live, nx2, fx), jnp.where(live, ny2, fy)
            x, y = jnp.where(live, x + dx, x), jnp.where(live, y + dy, y)
            heading = jnp.where(live, wrap(heading + dth), heading)
            gap = clearance(x, y)
            collided = collided | (live & (gap <= 0.0))
            reached = reached | (live & ~collided & (d_rt(x, y) <= c.goal_radius))
        steps = st["steps"] + 1
        son = sonar(x, y, heading)
        rt = three_way(d_prev, d_rt(x, y), rw["target_dead_band"], rw["target_closer"], rw["target_farther"])
        s_now = jnp.minimum(rw["static_sense_range"], son.min())
        rs = jnp.where(collided, rw["static_collision"],
                       three_way(s_prev, s_now, rw["static_dead_band"], rw["static_closer"], rw["static_farther"]))
        reward = rt + 0.0 + rs + jnp.where(reached, rw["goal"], 0.0)
        terminated = collided | reached
        ended = terminated | (steps >= c.max_steps)
        s2 = observe(x, y, heading, son)
        # eq. 5 and eq. 4.
        target = reward + jnp.where(terminated, 0.0, c.gamma * forward(p, s2)[1].max())
        step = c.lr * (target - jnp.where(hot, q, 0.0).sum())
        delta = step * jnp.where(hot[:, None], p["w2"], 0.0).sum(axis=0) * (hid * (1.0 - hid))
        p = {"w1": p["w1"] + delta[:, None] * s[None, :], "b1": p["b1"] + delta,
             "w2": p["w2"] + jnp.where(hot[:, None], step * hid[None, :], 0.0), "b2": p["b2"] + jnp.where(hot, step, 0.0)}
        # The lane's episode ended: back to the start, next epoch.
        new = {
            "p": p,
            "x": jnp.where(ended, x0, x), "y": jnp.where(ended, y0, y), "heading": jnp.where(ended, th0, heading),
            "sonar": jnp.where(ended, son0, son), "steps": jnp.where(ended, 0, steps),
            "epoch": st["epoch"] + ended.astype(jnp.int32),
            "s": jnp.where(ended, observe(x0, y0, th0, son0), s2),
        }
        return new, ended

    def init_lane(key):
        k1, k2, k3, k4 = jax.random.split(key, 4)
        u = lambda k, s: jax.random.uniform(k, s, jnp.float64, -c.init_range, c.init_range)
        p = {"w1": u(k1, (c.hidden, 7)), "b1": u(k2, (c.hidden,)), "w2": u(k3, (7, c.hidden)), "b2": u(k4, (7,))}
        return {"p": p, "x": jnp.float64(x0), "y": jnp.float64(y0), "heading": jnp.float64(th0),
                "sonar": son0, "steps": jnp.int32(0), "epoch": jnp.int32(0), "s": observe(x0, y0, th0, son0)}

    key = jax.random.PRNGKey(7)
    key, k0 = jax.random.split(key)
    lanes0 = jax.vmap(init_lane)(jax.random.split(k0, lanes))
    vstep = jax.vmap(lane_step)
    out, notes = {}, {"lanes": lanes}

    # One uniform per lane and step (Boltzmann's draw), drawn for a block of steps by a call of
    # its own: drawn inside the step's program, XLA fused the threefry generator into its many
    # consumers and the step ran 25× slower (measured here).
    draw = jax.jit(lambda key, n: jax.random.uniform(key, (n, lanes), jnp.float64), static_argnums=1)

    # (a) lax.scan over a block of steps, the lanes vmapped.
    chunk = 20 if quick else 100
    run_scan = jax.jit(lambda states, u: lax.scan(vstep, states, u))

    # (b) The same step jitted alone and called from Python once per step: on this jaxlib, XLA's
    # CPU thunk runtime runs a large loop body slower than the same ops outside a loop
    # (jax-ml/jax#40150), so this may be the faster way to run the lanes here.
    run_one = jax.jit(lambda states, u: vstep(states, u)[0])

    for name, label in (("scan", "lax.scan"), ("stepwise", "jit per step")):
        states = lanes0
        n = chunk if name == "scan" else (20 if quick else 200)
        start = time.perf_counter()
        key, k = jax.random.split(key)
        u = draw(k, n)
        jax.block_until_ready(run_scan(states, u) if name == "scan" else run_one(states, u[0]))
        print(f"  jax lanes ({label}): compiled in {time.perf_counter() - start:.1f} s", flush=True)
        rates = []
        for _ in range(3):
            start = time.perf_counter()
            key, k = jax.random.split(key)
            u = draw(k, n)
            if name == "scan":
                states, _ = run_scan(states, u)
            else:
                for i in range(n):
                    states = run_one(states, u[i])
            jax.block_until_ready(states)
            rates.append(lanes * n / (time.perf_counter() - start))
        rate = statistics.median(rates)
        out[f"jax_lanes/{name}_fig7_{lanes}_seeds_env_steps"] = rate
        notes[f"{name}_steps_per_repeat"] = n
        print(f"  jax lanes ({label}), {lanes} lanes: {fmt(rate)} env-steps/s "
              f"(mean epoch reached {float(states['epoch'].mean()):.0f})", flush=True)
    return out, notes


# ---------------------------------------------------------------------------------------------
# Validation against a dump of qavoid's own environment and learner.


def validate(np, cfg, dump_path):
    np.seterr(divide="ignore", invalid="ignore", over="ignore")
    dump = json.loads(Path(dump_path).read_text())
    fixed = dump["fixed"]
    env = NumpyEnv(np, cfg)
    i = fixed["init"]
    agent = NumpyNnQ(np, cfg, np.reshape(i["w1"], (cfg.hidden, 7)), i["b1"], np.reshape(i["w2"], (7, cfg.hidden)), i["b2"])
    worst = {k: 0.0 for k in ("obs", "sonar", "pose", "d_rt", "reward", "q")}
    mismatches, outcomes = 0, {}
    s = env.observe()
    for r in fixed["steps"]:
        h, q = agent.forward(s)
        reward, terminated, truncated, outcome = env.step(r["a"])
        s2 = env.observe()
        agent.update(s, h, q, r["a"], reward, s2, terminated)
        dev = lambda a, b: float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float))))
        worst["obs"] = max(worst["obs"], dev(s2, r["obs"]))
        worst["sonar"] = max(worst["sonar"], dev(env.sonar, r["sonar"]))
        worst["pose"] = max(worst["pose"], dev([env.x, env.y, env.heading], [r["x"], r["y"], r["heading"]]))
        worst["d_rt"] = max(worst["d_rt"], abs(env.d_rt() - r["d_rt"]))
        worst["reward"] = max(worst["reward"], abs(reward - r["reward"]))
        worst["q"] = max(worst["q"], dev(q, r["q"]))
        if (terminated, truncated, outcome) != (r["terminated"], r["truncated"], r["outcome"]):
            mismatches += 1
        s = s2
        if outcome is not None:
            outcomes[outcome] = outcomes.get(outcome, 0) + 1
            env.reset()
            s = env.observe()
    f = fixed["final"]
    worst["final weights"] = max(float(np.max(np.abs(np.ravel(getattr(agent, k)) - np.ravel(f[k])))) for k in ("w1", "b1", "w2", "b2"))
    print(f"fixed actions, {len(fixed['steps'])} steps, episodes ended by {outcomes}:")
    for k, v in worst.items():
        print(f"  max |numpy − qavoid| {k}: {v:.3g}")
    print(f"  steps whose terminated/truncated/outcome differ: {mismatches}")
    # The whole seed, replayed with qavoid's initial weights and uniform draws.
    sd = dump["seed"]
    i = sd["init"]
    agent = NumpyNnQ(np, cfg, np.reshape(i["w1"], (cfg.hidden, 7)), i["b1"], np.reshape(i["w2"], (7, cfg.hidden)), i["b2"])
    draws = iter(sd["uniforms"])
    train, ev = run_seed(np, cfg, agent, lambda: next(draws))
    same = lambda a, b: a[0] == b[0] and a[2] == b[2] and abs(a[1] - b[1]) < 1e-9
    first_diff = next((k for k, (a, b) in enumerate(zip(train, sd["train"])) if not same(a, b)), None)
    eval_same = sum(ea == eb and same(a, b) for (ea, a), (eb, b) in zip(ev, sd["eval"]))
    f = sd["final"]
    wdiff = max(float(np.max(np.abs(np.ravel(getattr(agent, k)) - np.ravel(f[k])))) for k in ("w1", "b1", "w2", "b2"))
    ends = {o: sum(t[2] == o for t in train) for o in ("goal", "collision", "timeout")}
    print(f"whole fig7 seed 1 with qavoid's weights and draws: {len(train)} training episodes {ends}, "
          f"first differing episode: {first_diff}; evaluations equal: {eval_same}/{len(sd['eval'])}; "
          f"final weights max |diff| {wdiff:.3g}; env steps {sum(t[0] for t in train)} "
          f"(qavoid {sum(t[0] for t in sd['train'])})")


# ---------------------------------------------------------------------------------------------


def fmt(x):
    for unit, scale in (("G", 1e9), ("M", 1e6), ("k", 1e3)):
        if x >= scale:
            return f"{x / scale:.3g} {unit}"
    return f"{x:.3g}"


def machine():
    info = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    name = re.search(r"model name\s*:\s*(.*)", info)
    mhz = re.search(r"cpu MHz\s*:\s*([\d.]+)", info)
    flags = re.search(r"flags\s*:\s*(.*)", info)
    flags = flags.group(1).split() if flags else []
    return {
        "cpu": name.group(1) if name else platform.processor(),
        "mhz": float(mhz.group(1)) if mhz else None,
        "cores": os.cpu_count(),
        "avx512f": "avx512f" in flags,
        "fma": "fma" in flags,
        "os": f"{platform.system()} {platform.release()}",
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--core", type=int, default=max(os.sched_getaffinity(0)), help="the CPU to pin to")
    ap.add_argument("--out", default=str(ROOT / "results/bench/reference.json"))
    ap.add_argument("--quick", action="store_true", help="short timings, 40 epochs, fewer repeats")
    ap.add_argument("--validate", metavar="DUMP", help="compare with qavoid's dump and time nothing")
    ap.add_argument("--lanes", type=int, nargs="?", const=256, default=None,
                    help="also run the JAX lanes (part 3), with this many seeds (default 256)")
    ap.add_argument("--skip", default="", help="comma-separated parts to skip: forward, train")
    args = ap.parse_args()
    pin_one_core(args.core)
    skip = set(filter(None, args.skip.split(",")))
    try:
        import numpy as np
    except ImportError:
        sys.exit("NumPy is not installed: nothing to measure (pip install numpy \"jax[cpu]\")")
    try:
        import jax

        jax.config.update("jax_enable_x64", True)
        jax.config.update("jax_platforms", "cpu")
    except ImportError:
        jax = None
        print("JAX is not installed: skipping the JAX parts (pip install \"jax[cpu]\")", file=sys.stderr)
    cfg = Fig7(ROOT / "experiments/fig7.toml")
    if args.validate:
        validate(np, cfg, args.validate)
        return
    results, notes = {}, {}
    load_before = os.getloadavg()
    if "forward" not in skip:
        print("batched forward, NumPy", flush=True)
        results.update(forward_numpy(np, args.quick))
        if jax is not None:
            print("batched forward, JAX", flush=True)
            results.update(forward_jax(jax, args.quick))
    if "train" not in skip:
        print("fig7 seed, NumPy per-step loop", flush=True)
        r, notes["numpy_loop"] = train_numpy(np, cfg, args.quick)
        results.update(r)
    if args.lanes and "lanes" not in skip and jax is not None:
        print("fig7 training, JAX lanes", flush=True)
        r, notes["jax_lanes"] = train_jax(jax, cfg, args.quick, args.lanes)
        results.update(r)
    blas = "unknown"
    try:
        cfgs = np.show_config(mode="dicts")
        blas = f"{cfgs['Build Dependencies']['blas']['name']} {cfgs['Build Dependencies']['blas'].get('version', '')}".strip()
    except Exception:  # noqa: BLE001 (the BLAS name is only informative)
        pass
    out = {
        "command": "python benches/reference.py" + (" --quick" if args.quick else ""),
        "machine": machine(),
        "pinned_core": args.core,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "blas": blas,
        "jax": jax.__version__ if jax is not None else None,
        "jaxlib": (__import__("jaxlib").__version__ if jax is not None else None),
        "unit": "items per second (states/s for forward, env-steps/s for training); medians over repeats",
        "notes": notes,
        # One core is pinned, but the other's load (and the hypervisor's) still shows in the numbers.
        "load_average_1min": {"before": round(load_before[0], 2), "after": round(os.getloadavg()[0], 2)},
        "results": results,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
