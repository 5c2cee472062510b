"""Common random numbers for ARS: every candidate of one iteration is scored on the same start states.

sb3-contrib's ARS scores the ``2 * n_delta`` perturbed policies ``θ ± ν δ_i`` of an iteration one after
another, each with ``evaluate_policy(env, n_eval_episodes)`` on the training env; the env keeps drawing new
start states, so ``θ + ν δ_i`` and ``θ − ν δ_i`` are scored on *different* starts. Near the optimum the
antithetic difference ``r(θ + ν δ) − r(θ − ν δ) ≈ 2 ν δ·∇J`` is then swamped by the start-to-start spread of
the returns, and ARS's step (normalised by the returns' std) keeps a random component of about its learning
rate. :class:`CommonStarts` re-seeds the env at the start of each candidate's evaluation with a seed that
depends only on the iteration, so all candidates of an iteration see the same starts (and the same process
noise, where the task has any) and the difference keeps only the policies' effect. A new seed every iteration
keeps the starts fresh across iterations.

The wrapper relies on two facts of SB3 / sb3-contrib (2.x), checked by ``tests/test_common_starts.py``:
``evaluate_policy`` calls ``env.reset()`` exactly once per call (later episodes are auto-reset by the
``VecEnv``, continuing the re-seeded generator), and ``ARS.learn`` calls ``env.reset()`` once before the first
iteration. It is meant for ARS's synchronous evaluation (no ``async_eval``); the zoo therefore refuses it in an
entry with ``n_envs > 1``, for which rl-zoo3 evaluates candidates in ``AsyncEval`` workers.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from lqr_gym.validation import as_int

__all__ = ["CommonStarts"]


class CommonStarts(VecEnvWrapper):
    """Seed the wrapped ``VecEnv`` so that every candidate of an ARS iteration starts from the same states.

    Parameters
    ----------
    venv
        The training ``VecEnv`` (the one given to ``ARS``).
    candidates_per_iteration
        ``2 * n_delta``: the number of ``evaluate_policy`` calls (explicit resets) per ARS iteration.
    seed
        Base seed; iteration ``k`` uses a seed drawn from ``SeedSequence([seed, k])``. ``None`` (the default,
        and what a zoo entry gets) draws it from numpy's global generator, which SB3's ``set_random_seed`` (run
        before the env is built, here and in rl-zoo3) has seeded with the training seed.

    Notes
    -----
    The first explicit reset (``ARS.learn``'s set-up) is passed through unseeded; reset ``r ≥ 1`` starts
    candidate ``r − 1``, of iteration ``(r − 1) // candidates_per_iteration``.
    """

    def __init__(self, venv: VecEnv, candidates_per_iteration: int, seed: int | None = None) -> None:
        candidates_per_iteration = as_int("candidates_per_iteration", candidates_per_iteration, minimum=1)
        if seed is None:
            seed = int(np.random.randint(0, 2**31 - 1))  # noqa: NPY002 (the generator set_random_seed seeds)
        else:
            seed = as_int("seed", seed, minimum=0)
        super().__init__(venv)
        self.candidates_per_iteration = candidates_per_iteration
        self.base_seed = seed
        self.n_resets = 0

    def iteration_seed(self, iteration: int) -> int:
        """The env seed every candidate of ``iteration`` is evaluated from."""
        state = np.random.SeedSequence([self.base_seed, iteration]).generate_state(1)
        return int(state[0]) % (2**31 - self.num_envs)

    def reset(self) -> Any:
        candidate = self.n_resets - 1
        self.n_resets += 1
        if candidate >= 0:
            self.venv.seed(self.iteration_seed(candidate // self.candidates_per_iteration))
        return self.venv.reset()

    def step_wait(self) -> Any:
        return self.venv.step_wait()
