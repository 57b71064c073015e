"""A Minari dataset of shared-control demonstrations -> behaviour cloning -> pi_il-sc.

    pip install sasc[data,il]
    python examples/minari_bc.py --out runs/bc                      # full
    python examples/minari_bc.py --out /tmp/bc --participants 2 \\
        --trials 1 --max-time 8 --epochs 3 --episodes 1             # smoke (CI)

1. a study run in the passage (simulated participants, development seed);
2. ``sasc.data.minari_export.to_minari``: its shared-control trials as the
   Minari dataset ``sasc/passage-shared-v0`` (under ``--out``/minari);
3. ``minari.load_dataset`` -> (state, u_h) pairs -> ``train_policy`` (the
   paper's classifier network);
4. pi_il-sc: the cloned policy flies under :class:`SharedControl`.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import gymnasium as gym
import minari
import sasc.envs
from sasc.control import SharedControl
from sasc.data.minari_export import demonstrations, to_minari
from sasc.imitation.train import TrainConfig, train_policy
from sasc.study.runner import run_study, study_config

DATASET = "sasc/passage-shared-v0"


def main(argv: list[str] | None = None) -> dict[str, object]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="directory for the run and the dataset")
    p.add_argument("--participants", type=int, default=10)
    p.add_argument("--trials", type=int, default=10)
    p.add_argument("--max-time", type=float, default=60.0, help="trial time limit (s)")
    p.add_argument("--epochs", type=int, default=200)
    p.add_argument("--episodes", type=int, default=20, help="pi_il-sc evaluation episodes")
    p.add_argument("--seed", type=int, default=0, help="a development seed (< 100)")
    args = p.parse_args(argv)
    out = Path(args.out)
    os.environ["MINARI_DATASETS_PATH"] = str(out / "minari")
    config = study_config(
        args.participants,
        args.trials,
        ("passage",),
        seed=args.seed,
        options={"max_time_s": args.max_time},
    )
    run_study(out / "run", config, executor="serial", progress=False)
    if DATASET in minari.list_local_datasets():
        minari.delete_dataset(DATASET)
    to_minari(out / "run", DATASET, env="passage")
    dataset = minari.load_dataset(DATASET)
    demos = demonstrations(dataset, "passage", label="u_h")
    print(f"{DATASET}: {dataset.total_episodes} episodes, {len(demos)} (state, u_h) pairs")
    policy = train_policy(demos, TrainConfig(epochs=args.epochs, seed=args.seed), progress=False)
    env = SharedControl(gym.make(sasc.envs.ENV_IDS["passage"]))
    outcomes = []
    for k in range(args.episodes):
        obs, info = env.reset(seed=args.seed + k)
        while True:
            obs, _, term, trunc, info = env.step(policy.policy.act(obs))
            if term or trunc:
                break
        outcomes.append(info["outcome"] or "timeout")
    success = outcomes.count("success") / len(outcomes)
    print(f"pi_il-sc: success {success:.0%} over {len(outcomes)} episodes ({outcomes})")
    return {"episodes": dataset.total_episodes, "pairs": len(demos), "outcomes": outcomes}


if __name__ == "__main__":
    main()
