"""Train with rl-zoo3 on the zoo's entry, then score on the registered task with ``lqr-gym evaluate``.

rl-zoo3's ``enjoy`` replays the zoo's *training* env_kwargs (e.g. short training episodes), so its scores are
not the task's; ``lqr-gym evaluate`` always scores on the registered task (docs/rl-zoo3.md).

Run from the repository root: ``.venv/bin/python examples/rl_zoo3_train_and_score.py``
(``LQR_GYM_EXAMPLE_STEPS`` sets the training budget).
"""

import os
import subprocess
import sys
import tempfile
from pathlib import Path

steps = os.environ.get("LQR_GYM_EXAMPLE_STEPS", "20000")
zoo = Path(__file__).resolve().parents[1] / "agents" / "ppo.yml"
bindir = Path(sys.executable).parent
with tempfile.TemporaryDirectory() as logs:
    subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "lqr_gym/LinearPendulum-v0",
         "--gym-packages", "lqr_gym", "--conf-file", str(zoo), "-n", steps, "--eval-freq", "-1", "--seed", "0",
         "--device", "cpu", "-f", logs],
        check=True, stdout=subprocess.DEVNULL,
    )
    model = next(Path(logs).glob("ppo/*/lqr_gym-LinearPendulum-v0.zip"))
    # The model's vecnormalize.pkl (if the entry normalises) is found beside it and read without unpickling code.
    subprocess.run([str(bindir / "lqr-gym"), "evaluate", "LinearPendulum-v0", "--agent", str(model),
                    "--episodes", "200"], check=True)
