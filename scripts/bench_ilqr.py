"""Benchmarks of iLQR / DDP (:mod:`lqr_gym.optimizers`) on the swing-up tasks, against a plain NumPy iLQR and L-BFGS-B.

Run: ``.venv/bin/python scripts/bench_ilqr.py`` (or ``make bench``). Prints a table and writes
``results/bench_ilqr.json`` and ``results/swingup.png`` (θ, θ̇, u over time and the cost per iteration).

What is measured (DESIGN.md, "Named benchmark problems"; issue "Nonlinear pendulum and cart-pole tasks with
iLQR and DDP agents"):

* the **swing-up benchmark** (``PendulumSwingUp-v0`` defaults, x0 = (π, 0), |u| ≤ 3, T = 100): final cost
  against the best known 406.045 (θ wrapped; must be reached), iterations, median ms to convergence over
  several runs (single solve from the winning start, and the whole multi-start strategy: target ≤ 20 ms),
  ms per iteration (target ≤ 0.1 ms, i.e. ≥ 10× trajax's jitted CPU iLQR at ≈1.2 ms) and the ratio against a
  **plain NumPy iLQR** written below (per-step loops, tanh-squashed torque, no box QP; target ≥ 50×);
* the same for ``CartPoleSwingUp-v0`` (target ≤ 0.2 ms per iteration);
* an MPC episode: T = 100 steps, replanning at every step warm-started from the shifted plan (target
  ≤ 100 ms per episode);
* an **independent check of the reference**: ``scipy.optimize.minimize(method="L-BFGS-B")`` with bounds over
  the 100 controls from 33 starts, with the pendulum, cost and adjoint gradient written out here in floats
  — for the cost as specified (θ wrapped) and, to explain where 632.19 comes from, with θ *not* wrapped;
* receding-horizon MPC vs the closed-loop plan vs open-loop replay under process noise.

Timings are medians (or best-of) on a shared 2-core machine with single-threaded BLAS; the load average is
recorded in the JSON and printed. The first run compiles the numba kernels (cached on disk afterwards);
every timing here is taken after a warm-up solve.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # single-threaded BLAS (issue #10)
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, cast  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

import lqr_gym  # noqa: E402
from lqr_gym.agents.ilqr import ILQRAgent  # noqa: E402
from lqr_gym.costs import QuadraticCost  # noqa: E402
from lqr_gym.envs.nonlinear import NonlinearControlEnv  # noqa: E402
from lqr_gym.optimizers import ILQRResult, ddp, ilqr, initial_control_sequences, solve_multistart  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS_JSON = ROOT / "results" / "bench_ilqr.json"
RESULTS_PNG = ROOT / "results" / "swingup.png"
REFERENCE = 406.045  # DESIGN.md: best known swing-up cost, θ wrapped as specified
TRAJAX_MS_PER_ITER = 1.2  # DESIGN.md: trajax's jit-compiled CPU iLQR on this machine


# --------------------------------------------------------------------------- the plain NumPy baseline
def pendulum_plain() -> tuple[Callable[..., np.ndarray], Callable[..., tuple[np.ndarray, np.ndarray]]]:
    """The benchmark pendulum as plain per-step NumPy functions (the notes' (2.1.2)/(2.1.3), g=10, ml²=1)."""
    dt, h, a = 0.05, 0.5 * 0.05**2, 10.0

    def f(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        acc = a * np.sin(x[0]) + u[0]
        return np.array([x[0] + dt * x[1] + h * acc, x[1] + dt * acc])

    def jac(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = a * np.cos(x[0])
        return np.array([[1 + h * c, dt], [dt * c, 1.0]]), np.array([[h], [dt]])

    return f, jac


def cartpole_plain() -> tuple[Callable[..., np.ndarray], Callable[..., tuple[np.ndarray, np.ndarray]]]:
    """The cart-pole of CartPoleSwingUp-v0 (Florian 2007, Taylor step) as per-step NumPy, Jacobians by differences."""
    M, mp, l, g, dt = 1.1, 0.1, 0.5, 9.8, 0.05
    mpl, m11, h = mp * l, 4.0 / 3.0 * mp * l**2, 0.5 * dt**2

    def f(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        s, c = np.sin(x[2]), np.cos(x[2])
        Mm = np.array([[M, mpl * c], [mpl * c, m11]])
        acc = np.linalg.solve(Mm, np.array([u[0] + mpl * x[3] ** 2 * s, mpl * g * s]))
        return np.array([x[0] + dt * x[1] + h * acc[0], x[1] + dt * acc[0],
                         x[2] + dt * x[3] + h * acc[1], x[3] + dt * acc[1]])

    def jac(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # central differences (faster here than calling the model's analytic Jacobians one step at a time)
        eps = 1e-6
        A = np.empty((4, 4))
        for i in range(4):
            e = np.zeros(4)
            e[i] = eps
            A[:, i] = (f(x + e, u) - f(x - e, u)) / (2 * eps)
        B = ((f(x, u + eps) - f(x, u - eps)) / (2 * eps))[:, None]
        return A, B

    return f, jac


def plain_ilqr(
    f: Callable[..., np.ndarray],
    jac: Callable[..., tuple[np.ndarray, np.ndarray]],
    Q: np.ndarray,
    R: np.ndarray,
    Qf: np.ndarray,
    angle: int,
    x0: np.ndarray,
    T: int,
    umax: float,
    max_iter: int = 200,
) -> dict[str, Any]:
    """A straightforward iLQR: per-step loops everywhere, torque squashed as ``u = umax·tanh(w)``, no box QP.

    Cost ``Σ dᵀQd + uᵀRu + d_Tᵀ Qf d_T`` (``d`` = state with the angle wrapped); the backward pass is the
    textbook Q-function recursion with ``np.linalg.solve`` and ``Q_uu + μI`` regularisation (×10 / ÷10),
    the forward pass a backtracking search accepting any decrease; stop at a relative decrease < 1e-6.
    """
    n = x0.shape[0]

    def wrap(x: np.ndarray) -> np.ndarray:
        d = x.copy()
        d[angle] = math.pi - (math.pi - d[angle]) % (2 * math.pi)
        return d

    def rollout(W: np.ndarray, X_ref: np.ndarray | None = None, K: Any = None, k: Any = None,
                alpha: float = 1.0) -> tuple[np.ndarray, np.ndarray, float]:
        X = np.zeros((T + 1, n))
        X[0] = x0
        Wn = W.copy()
        J = 0.0
        for t in range(T):
            if X_ref is not None:
                dx = X[t] - X_ref[t]
                Wn[t] = W[t] + alpha * k[t] + K[t] @ dx
            u = umax * np.tanh(Wn[t])
            d = wrap(X[t])
            J += d @ Q @ d + u @ R @ u
            X[t + 1] = f(X[t], u)
        d = wrap(X[T])
        return X, Wn, float(J + d @ Qf @ d)

    W = np.zeros((T, 1))
    X, W, J = rollout(W)
    Q2, R2, Qf2, eye_k = 2 * Q, 2 * R, 2 * Qf, np.eye(1)
    mu = 1.0
    costs, times = [J], []
    t_start = time.perf_counter()
    for _ in range(max_iter):
        t_it = time.perf_counter()
        # derivatives, per step
        As, Bs, lxs, lus, lxxs, luus = [], [], [], [], [], []
        for t in range(T):
            u = umax * np.tanh(W[t])
            du = umax * (1 - np.tanh(W[t]) ** 2)
            A, B = jac(X[t], u)
            As.append(A)
            Bs.append(B * du)
            d = wrap(X[t])
            lxs.append(Q2 @ d)
            lus.append(R2 @ u * du)
            lxxs.append(Q2)
            luus.append(R2 * du * du)
        d = wrap(X[T])
        Vx, Vxx = Qf2 @ d, Qf2
        Ks: list[np.ndarray | None] = [None] * T
        ks: list[np.ndarray | None] = [None] * T
        for t in range(T - 1, -1, -1):
            A, B = As[t], Bs[t]
            Qx = lxs[t] + A.T @ Vx
            Qu = lus[t] + B.T @ Vx
            Qxx = lxxs[t] + A.T @ Vxx @ A
            Quu = luus[t] + B.T @ Vxx @ B + mu * eye_k
            Qux = B.T @ Vxx @ A
            k = -np.linalg.solve(Quu, Qu)
            K = -np.linalg.solve(Quu, Qux)
            Vx = Qx + K.T @ Quu @ k + K.T @ Qu + Qux.T @ k
            Vxx = Qxx + K.T @ Quu @ K + K.T @ Qux + Qux.T @ K
            Vxx = 0.5 * (Vxx + Vxx.T)
            Ks[t], ks[t] = K, k
        accepted = False
        alpha = 1.0
        while alpha > 1e-4:
            Xn, Wn, Jn = rollout(W, X, Ks, ks, alpha)
            if Jn < J:
                accepted = True
                break
            alpha *= 0.5
        times.append(time.perf_counter() - t_it)
        if not accepted:
            mu *= 10.0
            if mu > 1e10:
                break
            continue
        mu = max(mu / 10.0, 1e-6)
        rel = (J - Jn) / J
        X, W, J = Xn, Wn, Jn
        costs.append(J)
        if rel < 1e-6:
            break
    total = time.perf_counter() - t_start
    return {"cost": J, "iterations": len(times), "ms_per_iter": 1e3 * total / max(len(times), 1),
            "total_ms": 1e3 * total, "costs": costs, "final_state": X[-1].tolist()}


# --------------------------------------------------------------------------- the L-BFGS-B reference
def swing_cost_grad(U: np.ndarray, wrap_angle: bool = True) -> tuple[float, np.ndarray]:
    """The swing-up cost of ``U`` (100 torques) and its gradient by the adjoint method, in plain floats."""

    def wrap(a: float) -> float:
        return math.pi - (math.pi - a) % (2 * math.pi) if wrap_angle else a

    T, dt, h = len(U), 0.05, 0.5 * 0.05**2
    th, om = [math.pi], [0.0]
    for t in range(T):
        acc = 10.0 * math.sin(th[t]) + U[t]
        th.append(th[t] + dt * om[t] + h * acc)
        om.append(om[t] + dt * acc)
    total = sum(wrap(th[t]) ** 2 + 0.1 * om[t] ** 2 + 0.01 * U[t] ** 2 for t in range(T))
    total += 100.0 * wrap(th[T]) ** 2 + 10.0 * om[T] ** 2
    l_th, l_om = 200.0 * wrap(th[T]), 20.0 * om[T]
    g = np.empty(T)
    for t in range(T - 1, -1, -1):
        d = 10.0 * math.cos(th[t])
        g[t] = 0.02 * U[t] + h * l_th + dt * l_om
        l_th, l_om = 2 * wrap(th[t]) + l_th * (1 + h * d) + l_om * dt * d, 0.2 * om[t] + dt * l_th + l_om
    return total, g


def lbfgsb(U0: np.ndarray, wrap_angle: bool = True) -> Any:
    return minimize(swing_cost_grad, U0, args=(wrap_angle,), jac=True, method="L-BFGS-B",
                    bounds=[(-3.0, 3.0)] * len(U0),
                    options={"maxiter": 15000, "maxfun": 30000, "ftol": 1e-15, "gtol": 1e-9})


def lbfgsb_swingup(starts: int, wrap_angle: bool, seed: int = 0) -> dict[str, Any]:
    """L-BFGS-B with bounds |u| ≤ 3 over the 100 swing-up controls from ``starts`` starts (zeros + uniform)."""
    rng = np.random.default_rng(seed)
    values = []
    t0 = time.perf_counter()
    for i in range(starts):
        U0 = np.zeros(100) if i == 0 else rng.uniform(-3, 3, 100)
        values.append(float(lbfgsb(U0, wrap_angle).fun))
    return {"best": min(values), "median": float(np.median(values)), "starts": starts, "wrapped": wrap_angle,
            "sorted": sorted(values)[:5], "seconds": time.perf_counter() - t0}


# --------------------------------------------------------------------------- timing helpers
def median_ms(fn: Callable[[], ILQRResult], runs: int) -> tuple[float, ILQRResult]:
    times, res = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        res = fn()
        times.append(time.perf_counter() - t0)
    assert res is not None
    return 1e3 * statistics.median(times), res


def task_bench(task: str, runs: int, plain: tuple[Callable[..., Any], Callable[..., Any]],
               perturbation: float) -> dict[str, Any]:
    env = gym.make(f"lqr_gym/{task}")
    base = cast(NonlinearControlEnv, env.unwrapped)
    model, cost, T, bound, x0 = base.model, base.cost, base.horizon, base.action_bound, base.x0_mean
    assert isinstance(cost, QuadraticCost), "the plain baseline reads Q, R, Qf and the wrapped angle off the cost"
    out: dict[str, Any] = {"task": task, "horizon": T, "action_bound": bound}
    ms_multi, multi = median_ms(
        lambda: solve_multistart(model, cost, x0, horizon=T, lower=-bound, upper=bound), runs)
    start = initial_control_sequences(T, model.m, -bound, bound, dt=model.dt)[multi.start]
    ms_single, single = median_ms(lambda: ilqr(model, cost, x0, start, lower=-bound, upper=bound), runs)
    # DDP from a small perturbation of the iLQR optimum (from the portfolio it ends in a worse basin):
    # how fast DDP's second-order steps converge, and that it returns to the same optimum. The perturbation
    # must stay in the optimum's basin: on the cart-pole (T = 150) 1e-3 already takes the open-loop cost from
    # 548 to 2290, and iLQR and DDP alike then converge to another stationary point (~1052-1055, five extra
    # pole turns; projected gradient 1e-6 there); 1e-5 returns to the optimum.
    U_near = np.clip(multi.U + perturbation * np.random.default_rng(0).normal(size=multi.U.shape), -bound, bound)
    ms_ddp, ddp_res = median_ms(lambda: ddp(model, cost, x0, U_near, lower=-bound, upper=bound), runs)
    _, ilqr_near = median_ms(lambda: ilqr(model, cost, x0, U_near, lower=-bound, upper=bound), 1)
    per_iter = [ms_single / single.iterations]
    # ms per iteration from the iteration log of repeated single solves (less noisy)
    for _ in range(runs):
        r = ilqr(model, cost, x0, start, lower=-bound, upper=bound)
        per_iter.append(1e3 * r.solve_time / r.iterations)
    ms_it = statistics.median(per_iter)
    angle = cost.wrap[0]
    Qf = cost.Qf
    base_runs = [plain_ilqr(plain[0], plain[1], cost.Q, cost.R, Qf, angle, x0, T, bound)
                 for _ in range(max(1, runs // 2))]
    baseline = min(base_runs, key=lambda r: r["ms_per_iter"])
    theta_T = float(math.pi - (math.pi - multi.X[-1, angle]) % (2 * math.pi))
    out.update({
        "ilqr_cost": multi.cost, "winning_start": multi.start, "converged": multi.converged,
        "reason": multi.reason, "final_theta": theta_T, "final_theta_dot": float(multi.X[-1, angle + 1]),
        "multistart_iterations": multi.iterations, "multistart_ms_median": ms_multi,
        "single_iterations": single.iterations, "single_ms_median": ms_single, "ms_per_iter": ms_it,
        "ddp_perturbation": perturbation, "ddp_cost_near_optimum": ddp_res.cost, "ddp_iterations": ddp_res.iterations,
        "ddp_ms_per_iter": ms_ddp / max(ddp_res.iterations, 1), "ilqr_iterations_near_optimum": ilqr_near.iterations,
        "plain_cost": baseline["cost"], "plain_iterations": baseline["iterations"],
        "plain_ms_per_iter": baseline["ms_per_iter"],
        "speedup_per_iter": baseline["ms_per_iter"] / ms_it,
        "_result": multi, "_plain_costs": baseline["costs"],
    })
    return out


def mpc_bench(solution: ILQRResult, seeds: int, sigma: float) -> dict[str, Any]:
    """Mean cost over seeds of replay / closed-loop plan / MPC under process noise x' = f(x, u) + N(0, σ²I)."""
    env = gym.make("lqr_gym/PendulumSwingUp-v0")
    base = cast(NonlinearControlEnv, env.unwrapped)
    model, cost, obs_map = base.model, base.cost, base.observation_map
    x0 = np.array([np.pi, 0.0])

    def run(policy: Any, seed: int) -> float:
        rng = np.random.default_rng(seed)
        x, J, state = x0.copy(), 0.0, None
        for t in range(100):
            obs = obs_map.observation_from_state(x)  # the env's [cos θ, sin θ, θ̇]
            if isinstance(policy, np.ndarray):
                u = policy[t]
            else:
                u, state = policy.predict(obs, state, episode_start=np.array([t == 0]))
            J += float(cost.stage(x, u))
            x = model.step(x, u) + sigma * rng.normal(size=2)
        return J + float(cost.terminal(x))

    closed = ILQRAgent(model, cost, 100, x0_mean=x0, action_bound=3.0, plan=solution, observation_map=obs_map)
    out: dict[str, Any] = {"sigma": sigma, "seeds": seeds}
    for name, policy in [("replay", solution.U), ("closed_loop", closed)] + [
        (f"mpc_every_{r}", ILQRAgent(model, cost, 100, x0_mean=x0, action_bound=3.0, plan=solution, mpc=True,
                                     replan_every=r, observation_map=obs_map)) for r in (1, 5)
    ]:
        t0 = time.perf_counter()
        costs = [run(policy, s) for s in range(seeds)]
        seconds = time.perf_counter() - t0
        out[name] = {"mean": float(np.mean(costs)), "sem": float(np.std(costs, ddof=1) / math.sqrt(seeds)),
                     "seconds": seconds, "ms_per_episode": 1e3 * seconds / seeds}
    return out


# --------------------------------------------------------------------------- plot
def plot(result: ILQRResult, plain_costs: list[float], lbfgsb_best: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    T = result.U.shape[0]
    t = np.arange(T + 1) * 0.05
    theta = result.X[:, 0]  # continuous (as the model integrates it); the cost wraps it
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    ax = axes[0, 0]
    ax.plot(t, theta)
    for level in range(-2, 3):
        upright = level % 2 == 0
        ax.axhline(level * np.pi, color="tab:green" if upright else "grey", lw=0.6, ls="-" if upright else ":")
    ax.set(xlabel="time (s)", ylabel="θ (rad)", title="angle (green: upright θ ≡ 0, dotted: hanging θ ≡ π)")
    ax = axes[0, 1]
    ax.plot(t, result.X[:, 1], color="tab:orange")
    ax.set(xlabel="time (s)", ylabel="θ̇ (rad/s)", title="angular velocity")
    ax = axes[1, 0]
    ax.step(t[:-1], result.U[:, 0], where="post", color="tab:green")
    ax.axhline(3.0, color="grey", ls="--", lw=0.8)
    ax.axhline(-3.0, color="grey", ls="--", lw=0.8)
    ax.set(xlabel="time (s)", ylabel="u (N·m)", title="torque (|u| ≤ 3)")
    ax = axes[1, 1]
    ax.plot(np.arange(len(result.costs)), result.costs, marker="o", ms=3, label=f"lqr_gym iLQR ({result.start})")
    ax.plot(np.arange(len(plain_costs)), plain_costs, marker=".", ms=3, label="plain NumPy iLQR (tanh)")
    ax.axhline(REFERENCE, color="tab:red", ls="--", lw=0.8, label=f"DESIGN reference {REFERENCE}")
    ax.axhline(lbfgsb_best, color="tab:purple", ls=":", lw=0.8, label=f"L-BFGS-B, 33 starts: {lbfgsb_best:.2f}")
    ax.set_yscale("log")
    ax.set(xlabel="iteration", ylabel="cost", title="cost per iteration")
    ax.legend(fontsize=8)
    fig.suptitle(f"Pendulum swing-up (x0 = (π, 0), T = 100): iLQR cost {result.cost:.2f}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------- main
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=7, help="repeats for the median timings")
    parser.add_argument("--starts", type=int, default=33, help="L-BFGS-B starts")
    parser.add_argument("--mpc-seeds", type=int, default=10)
    parser.add_argument("--quick", action="store_true", help="fewer repeats/starts (smoke test)")
    args = parser.parse_args()
    if args.quick:
        args.runs, args.starts, args.mpc_seeds = 2, 3, 2
    load_before = os.getloadavg()
    # compile / load the cached kernels first
    warm = cast(NonlinearControlEnv, gym.make("lqr_gym/PendulumSwingUp-v0").unwrapped)
    solve_multistart(warm.model, warm.cost, warm.x0_mean, horizon=warm.horizon, lower=-3.0, upper=3.0)
    swing = task_bench("PendulumSwingUp-v0", args.runs, pendulum_plain(), perturbation=1e-3)
    cart = task_bench("CartPoleSwingUp-v0", max(1, args.runs // 2), cartpole_plain(), perturbation=1e-5)
    lb_wrapped = lbfgsb_swingup(args.starts, wrap_angle=True)
    lb_unwrapped = lbfgsb_swingup(args.starts, wrap_angle=False)
    lb_unwrapped_seed1 = lbfgsb_swingup(args.starts, wrap_angle=False, seed=1)
    # the unwrapped-θ problem (where the 632.19 reference appears to come from), solved by iLQR too
    unwrapped_cost = QuadraticCost(Q=np.diag([1.0, 0.1]), R=[[0.01]], Qf=np.diag([100.0, 10.0]))
    swing_base = cast(NonlinearControlEnv, gym.make("lqr_gym/PendulumSwingUp-v0").unwrapped)
    ilqr_unwrapped = solve_multistart(swing_base.model, unwrapped_cost, np.array([np.pi, 0.0]), horizon=100,
                                      lower=-3.0, upper=3.0)
    polish = lbfgsb(swing["_result"].U[:, 0])
    mpc = mpc_bench(swing["_result"], args.mpc_seeds, 0.01)
    plot(swing["_result"], swing["_plain_costs"], lb_wrapped["best"], RESULTS_PNG)

    rows = [
        ("swing-up cost (iLQR, multi-start)", f"{swing['ilqr_cost']:.3f}", f"best known {REFERENCE} (reach it)"),
        ("  vs best known", f"{swing['ilqr_cost'] - REFERENCE:+.4f}", "target ≤ +0.001"),
        ("  L-BFGS-B 33 starts, θ wrapped", f"{lb_wrapped['best']:.3f}", "independent, cost as specified"),
        ("  L-BFGS-B 33 starts, θ unwrapped", f"{lb_unwrapped['best']:.3f}, {lb_unwrapped_seed1['best']:.3f}",
         "two start seeds; same ballpark as 632.19"),
        ("  iLQR on the unwrapped cost", f"{ilqr_unwrapped.cost:.3f}", ""),
        ("  final |θ|, |θ̇|", f"{abs(swing['final_theta']):.1e}, {abs(swing['final_theta_dot']):.1e}", "< 0.03"),
        ("  iterations (winning start: alone / in multi-start)",
         f"{swing['single_iterations']} / {swing['multistart_iterations']}", f"start {swing['winning_start']}"),
        ("  ms to convergence (winning start / whole multi-start)", f"{swing['single_ms_median']:.1f} / "
         f"{swing['multistart_ms_median']:.1f}", "median; multi-start target ≤ 20 ms"),
        ("  ms per iteration", f"{swing['ms_per_iter']:.3f}",
         f"target ≤ 0.1 ({TRAJAX_MS_PER_ITER / swing['ms_per_iter']:.1f}x trajax's {TRAJAX_MS_PER_ITER} ms; "
         "target ≥ 10x)"),
        ("  plain NumPy iLQR (tanh)", f"{swing['plain_cost']:.1f} in {swing['plain_iterations']} it, "
         f"{swing['plain_ms_per_iter']:.2f} ms/it", "measured in this run"),
        ("  speed-up per iteration", f"{swing['speedup_per_iter']:.1f}x", "target ≥ 50x"),
        (f"  DDP from the optimum + {swing['ddp_perturbation']:.0e} noise", f"{swing['ddp_cost_near_optimum']:.3f} in "
         f"{swing['ddp_iterations']} it", f"{swing['ddp_ms_per_iter']:.2f} ms/it "
         f"(iLQR: {swing['ilqr_iterations_near_optimum']} it)"),
        ("cart-pole swing-up cost", f"{cart['ilqr_cost']:.3f}", f"start {cart['winning_start']}, "
         f"final θ {cart['final_theta']:.1e}"),
        ("  iterations (winning start: alone / in multi-start)",
         f"{cart['single_iterations']} / {cart['multistart_iterations']}", ""),
        ("  ms to convergence (winning start / whole multi-start)",
         f"{cart['single_ms_median']:.1f} / {cart['multistart_ms_median']:.1f}", f"T={cart['horizon']}"),
        ("  ms per iteration", f"{cart['ms_per_iter']:.3f}", "target ≤ 0.2"),
        ("  plain NumPy iLQR (tanh)", f"{cart['plain_cost']:.1f} in {cart['plain_iterations']} it, "
         f"{cart['plain_ms_per_iter']:.2f} ms/it", ""),
        ("  speed-up per iteration", f"{cart['speedup_per_iter']:.1f}x", ""),
        (f"  DDP from the optimum + {cart['ddp_perturbation']:.0e} noise", f"{cart['ddp_cost_near_optimum']:.3f} in "
         f"{cart['ddp_iterations']} it", f"{cart['ddp_ms_per_iter']:.2f} ms/it "
         f"(iLQR: {cart['ilqr_iterations_near_optimum']} it)"),
        ("MPC under noise σ=0.01 (mean cost)", f"replay {mpc['replay']['mean']:.1f}, closed loop "
         f"{mpc['closed_loop']['mean']:.1f}", f"MPC/1 {mpc['mpc_every_1']['mean']:.1f}, "
         f"MPC/5 {mpc['mpc_every_5']['mean']:.1f}"),
        ("MPC episode, T=100, replan every step (warm start)", f"{mpc['mpc_every_1']['ms_per_episode']:.1f} ms",
         "target ≤ 100 ms per episode"),
        ("load average (1 min) before / after", f"{load_before[0]:.2f} / {os.getloadavg()[0]:.2f}",
         f"{os.cpu_count()} CPUs, shared"),
    ]
    width = max(len(r[0]) for r in rows)
    for name, value, note in rows:
        print(f"{name:<{width}}  {value:<34}  {note}")

    def clean(d: dict[str, Any]) -> dict[str, Any]:
        return {k: v for k, v in d.items() if not k.startswith("_")}

    report = {
        "lqr_gym_version": lqr_gym.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "reference": REFERENCE,
        "swingup": clean(swing),
        "swingup_U": swing["_result"].U[:, 0].tolist(),
        "cartpole": clean(cart),
        "lbfgsb_wrapped": lb_wrapped,
        "lbfgsb_unwrapped": lb_unwrapped,
        "lbfgsb_unwrapped_seed1": lb_unwrapped_seed1,
        "ilqr_unwrapped_cost": ilqr_unwrapped.cost,
        "lbfgsb_polish_of_ilqr": float(polish.fun),
        "mpc": mpc,
    }
    RESULTS_JSON.parent.mkdir(parents=True, exist_ok=True)
    RESULTS_JSON.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {RESULTS_JSON.relative_to(ROOT)} and {RESULTS_PNG.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
