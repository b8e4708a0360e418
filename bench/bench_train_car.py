"""Car PPO training: where the time goes, and success against training time, old vs new.

    .venv/bin/python bench/bench_train_car.py [--seeds 0 1 2 3 4] [--budget 120]
        [--max-steps N] [--settings old batched default ...] [--rewards learned expert]
        [--profile-only | --no-profile] [--studio TASK [--source S]] [--json FILE]

1. Profile (same run, same machine, both paths): CPU time per environment
   step of the per-env wrapper stack in a `DummyVecEnv` (the earlier path:
   gymnasium wrappers, pymunk, a `TaskMonitor` and the reward model per env)
   against the batched `CarVecEnv` (`CarBatch` + `BatchTaskMonitor` + the
   reward for the whole batch), per learned-reward call (one row against a
   batch), and per PPO gradient step at the batch sizes used, with 1 and 2
   torch threads.
2. Curves: for each setting, each seed's demonstrations are recorded, scored
   and the reward fitted as the car experiment does (`run_car_experiment`'s
   first phases), then PPO trains in chunks of 25 rollouts until `--budget`
   CPU seconds or `--max-steps`; after each chunk the policy is tested on the
   experiment's 100 seeded test episodes (deterministic, seeds seed + 10000
   ...; the tests are not counted as training time), and the chunk's training
   episodes' goal and violation rates are kept (settings are chosen on those,
   not on the tests). Printed: one JSON line per chunk, then a table of the
   first time each reached >= 90 %.
3. `--studio TASK [--source expert]`: the studio's quick training (the car world's
   quick preset) as Train runs it, on a few drives recorded first: the worker started
   and warmed as the screen opens, then S to the result; per run the wall and CPU s of
   the warm-up, of S to result and of spawn to result, and the 10 test episodes' success.

The machine may be shared: CPU time is printed beside wall time.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import tempfile
import time
from dataclasses import replace
from typing import Any

import numpy as np

from peg_studio.experiments.car import CAR_TASK, TEST_SEED_OFFSET
from peg_studio.learn.rl.ppo import (
    CAR_PPO,
    CarTrainingConfig,
    PPOConfig,
    demonstration_starts,
    learning_env,
    make_car_env,
    make_car_vec_env,
)
from peg_studio.worlds.car import DEFAULT_TIMESTEPS, QUICK_PRESET, WORLD

PREVIOUS = CarTrainingConfig(ppo=PPOConfig(), penalty=50.0, demo_start_share=0.0)
"""The defaults before issue 19's second pass: 8 cars x 128 steps, batch 256, 10 epochs, P = 50."""
THIRD_PASS = CarTrainingConfig(ppo=replace(CAR_PPO, normalize_reward=False), demo_start_share=0.0)
"""The defaults of issue 19's second and third passes: `CAR_PPO` without normalized rewards,
every episode from the task's start."""
SETTINGS: dict[str, CarTrainingConfig] = {
    "old": replace(PREVIOUS, batched=False),
    "batched": PREVIOUS,
    "32x64-5ep-p50": replace(PREVIOUS, ppo=THIRD_PASS.ppo),
    "32x64-lr1e-3-p50": replace(
        PREVIOUS, ppo=replace(THIRD_PASS.ppo, n_epochs=10, learning_rate=1e-3)
    ),
    "32x64-lr1e-3-b512-p50": replace(
        PREVIOUS, ppo=replace(THIRD_PASS.ppo, batch_size=512, n_epochs=10, learning_rate=1e-3)
    ),
    "32x64-5ep-p10": replace(PREVIOUS, ppo=THIRD_PASS.ppo, penalty=10.0),
    "32x64-5ep": THIRD_PASS,
    "32x64-5ep-lr1e-3": replace(THIRD_PASS, ppo=replace(THIRD_PASS.ppo, learning_rate=1e-3)),
    "128x16-5ep": replace(THIRD_PASS, ppo=replace(THIRD_PASS.ppo, n_envs=128, n_steps=16)),
    "default": CarTrainingConfig(),
}
"""old: the previous settings (8 wrapped envs x 128 steps, batch 256, 10 epochs, P = 50) on
the per-env path; batched: the same PPO on `CarVecEnv` (the same episodes, the same policy);
32x64-*: 32 batched cars x 64 steps, batch 1024 (a gradient step costs about the same at 1024
as at 256), 5 epochs at 3e-4 or 10 epochs at 1e-3, the hard-violation penalty P at 50 or 10,
or P = 0 (32x64-5ep: the second and third passes' default) at 3e-4 or 1e-3; 128x16-5ep: 128
cars x 16 steps (the last two tried for the studio's quick training, not kept); default:
`CarTrainingConfig()` (`CAR_PPO` with normalized rewards, P = 0, half the training episodes
from the demonstrations' states)."""


STUDIO_DRIVES = ["good"] * 4 + ["bad"]
"""A few drives, as a person records them before the first training: four good, one bad."""


def _cpu_per_step(env: Any, steps: int, n: int) -> float:
    env.reset()
    actions = np.tile(np.array([[0.6, 0.1]], dtype=np.float32), (n, 1))
    start = time.process_time()
    for _ in range(steps):
        env.step(actions)
    return (time.process_time() - start) / (steps * n)


def profile(task: Any, reward_model: Any) -> dict[str, float]:
    """Microseconds of CPU per env step, per reward call and per gradient step."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    out: dict[str, float] = {}
    config = PREVIOUS
    for reward in ("learned", "expert"):
        wrapped = make_vec_env(
            lambda r=reward: make_car_env(task, r, reward_model=reward_model, config=config),
            n_envs=8,
            seed=0,
            vec_env_cls=DummyVecEnv,
        )
        out[f"env step, {reward}, 8 wrapped envs (us)"] = 1e6 * _cpu_per_step(wrapped, 300, 8)
        for n in (8, 32, 128):
            batched = make_car_vec_env(
                task,
                reward,
                reward_model=reward_model,
                config=replace(config, ppo=replace(config.ppo, n_envs=n)),
            )
            batched.seed(0)
            steps = max(100, 8000 // n)
            out[f"env step, {reward}, batch of {n} (us)"] = 1e6 * _cpu_per_step(batched, steps, n)
    one = np.array([[5.0, 5.0]])
    many = np.tile(one, (32, 1))
    for label, rows in (("1 row", one), ("32 rows", many)):
        start = time.process_time()
        for _ in range(500):
            reward_model.predict(rows)
        out[f"learned reward call, {label} (us)"] = 1e6 * (time.process_time() - start) / 500
    for threads in (1, 2):
        torch.set_num_threads(threads)
        for ppo in (PREVIOUS.ppo, CAR_PPO):
            env = make_car_vec_env(
                task, "expert", config=replace(config, ppo=ppo), reward_model=None
            )
            model = PPO("MlpPolicy", env, seed=0, device="cpu", verbose=0, **ppo.sb3_kwargs())
            model.learn(ppo.n_envs * ppo.n_steps)  # one rollout and one update, warm
            start = time.process_time(), time.perf_counter()
            model.train()
            cpu, wall = time.process_time() - start[0], time.perf_counter() - start[1]
            steps = ppo.n_epochs * max(1, ppo.n_envs * ppo.n_steps // ppo.batch_size)
            key = f"gradient step, batch {ppo.batch_size}, {threads} thread(s)"
            out[f"{key} (us cpu)"] = 1e6 * cpu / steps
            out[f"{key} (us wall)"] = 1e6 * wall / steps
    torch.set_num_threads(1)
    out.update(same_settings(task, reward_model))
    return out


def same_settings(task: Any, reward_model: Any, steps: int = 16 * 1024) -> dict[str, float]:
    """Today's PPO settings on both paths for `steps`: CPU per step, and whether the two
    trained networks are identical (the batched envs give PPO the same episodes)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    config = PREVIOUS
    weights, out = [], {}
    for name in ("old", "batched"):
        if name == "old":
            env = make_vec_env(
                lambda: make_car_env(task, "learned", reward_model=reward_model, config=config),
                n_envs=config.ppo.n_envs,
                seed=0,
                vec_env_cls=DummyVecEnv,
            )
        else:
            env = make_car_vec_env(task, "learned", reward_model=reward_model, config=config)
        model = PPO("MlpPolicy", env, seed=0, device="cpu", verbose=0, **config.ppo.sb3_kwargs())
        started = time.process_time()
        model.learn(steps)
        out[f"PPO training step, today's settings, {name} path (us cpu)"] = (
            1e6 * (time.process_time() - started) / steps
        )
        weights.append([p.detach().clone() for p in model.policy.parameters()])
    same = all(torch.equal(a, b) for a, b in zip(*weights, strict=True))
    out["identical policy networks after training (1 = yes)"] = float(same)
    return out


def _training_outcomes() -> Any:
    """An SB3 callback that counts the training episodes that reached the goal or violated a
    hard spec (the training curve, which settings are chosen by; the tests only report)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Outcomes(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.episodes = self.goals = self.violations = 0

        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if done:
                    self.episodes += 1
                    self.goals += info["goal_reached"]
                    self.violations += info["hard_violation"]
            return True

        def take(self) -> dict[str, float]:
            n = max(1, self.episodes)
            rates = {"train_goal": self.goals / n, "train_violations": self.violations / n}
            self.episodes = self.goals = self.violations = 0
            return rates

    return Outcomes()


def curve(
    task: Any,
    reward_model: Any,
    reward: str,
    config: CarTrainingConfig,
    seed: int,
    budget: float,
    max_steps: int,
    starts: Any = None,
) -> list[dict[str, float]]:
    """Success on the 100 test episodes after each chunk of 25 rollouts, until `budget` s of
    training CPU or `max_steps` steps; with the training episodes' goal and violation rates.
    `starts`: the demonstrations' states, where `config.demo_start_share` of the batched
    training episodes begin (the test episodes begin at the task's start)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    from peg_studio.learn.rl.car_vec_env import run_episodes

    ppo = config.ppo
    if config.batched:
        env = make_car_vec_env(
            task, reward, reward_model=reward_model, config=config, starts=starts
        )
    else:
        env = make_vec_env(
            lambda: make_car_env(task, reward, reward_model=reward_model, config=config),
            n_envs=ppo.n_envs,
            seed=seed,
            vec_env_cls=DummyVecEnv,
        )
    model = PPO(
        "MlpPolicy", learning_env(env, ppo), seed=seed, device="cpu", verbose=0, **ppo.sb3_kwargs()
    )
    tests = make_car_vec_env(
        task,
        reward,
        reward_model=reward_model,
        config=replace(config, ppo=replace(ppo, n_envs=100)),
    )
    seeds = [seed + TEST_SEED_OFFSET + i for i in range(100)]
    chunk = 25 * ppo.n_envs * ppo.n_steps
    rows, wall, cpu = [], 0.0, 0.0
    outcomes = _training_outcomes()
    while cpu < budget and model.num_timesteps < max_steps:
        started = time.perf_counter(), time.process_time()
        model.learn(chunk, reset_num_timesteps=False, callback=outcomes)
        wall += time.perf_counter() - started[0]
        cpu += time.process_time() - started[1]
        success, violated, _, steps = run_episodes(
            tests, lambda o: model.predict(o, deterministic=True)[0], seeds
        )
        rows.append(
            {
                "steps": model.num_timesteps,
                "wall": round(wall, 1),
                "cpu": round(cpu, 1),
                "success": float(success.mean()),
                "violations": float(violated.mean()),
                "mean_steps": float(steps.mean()),
                **outcomes.take(),
            }
        )
        print(json.dumps({"seed": seed, "reward": reward, **rows[-1]}), flush=True)
    return rows


def fitted_reward(task: Any, seed: int) -> tuple[Any, Any]:
    """The car experiment's reward model for `seed` (demonstrations, scores, fit), and the
    states its demonstrations drove through (`demonstration_starts`)."""
    from peg_studio.experiments.car import record_car_demonstrations
    from peg_studio.learn import scoring
    from peg_studio.learn.car_reward import fit_car_reward, goal_states

    with tempfile.TemporaryDirectory() as folder:
        sessions = record_car_demonstrations(
            task, ["good"] * 6 + ["bad"] * 2, seed=seed, out_dir=folder
        )
        table = scoring.graph_scores(sessions, task, "learned")
        model = fit_car_reward(
            sessions, table.scores, task, seed=seed, top_states=goal_states(sessions)
        )
        return model, demonstration_starts(sessions)


def _studio_job(
    task_name: str, paths: list[str], request: Any, out: str, *, progress: Any = None
) -> dict:
    """The studio's training job (`train_job`, with the job's progress) in its worker, the
    worker's CPU clock read as the job starts (its warm-up: spawn and imports) and ends."""
    from peg_studio.ui.training import train_job

    started = time.process_time()
    result = train_job(task_name, paths, request, out, progress=progress)
    return {
        "warm-up cpu": started,
        "job cpu": time.process_time() - started,
        "evaluation": result["evaluation"],
        "replay episodes": len(result["replay"][1]) if result["replay"] else 0,
    }


def studio(
    task_name: str, seeds: list[int], drives: list[str], budget: int, source: str = "learned"
) -> list[dict]:
    """The studio's quick training as Train runs it, per seed, on `drives` recorded first:
    the worker started and warmed as Train's screen opens (`keep_worker_warm` with Train's
    imports), then S (the job sent to it) to its result. Per run: the warm-up's wall and
    CPU s, S to result (wall) and the job's CPU s in the worker; spawn to result (warm-up +
    S to result) is what a person waited before, when the worker was spawned at S."""
    import resource

    from peg_studio.experiments.demonstrations import record_synthetic
    from peg_studio.tasks import load_task
    from peg_studio.ui.jobs import JobRunner, JobState
    from peg_studio.ui.train import worker_imports
    from peg_studio.worlds import world_of
    from peg_studio.worlds.training import TrainRequest

    task = load_task(task_name)
    imports = worker_imports(world_of(task))
    runner = JobRunner()
    rows = []
    for seed in seeds:
        with tempfile.TemporaryDirectory() as folder:
            recorded = record_synthetic(task, task.make_env(), drives, seed=seed, out_dir=folder)
            paths = [str(session.path) for session in recorded]
            children = resource.getrusage(resource.RUSAGE_CHILDREN)
            spawned = time.perf_counter()
            runner.keep_worker_warm(imports)
            worker = runner.spare
            while not worker.warm:
                if not worker.alive:
                    raise SystemExit(f"the worker process ended ({worker.process.exitcode})")
                time.sleep(0.005)
            pressed = time.perf_counter()
            request = TrainRequest(source=source, seed=seed, budget=budget)
            job = runner.start_process(
                "train", "training", _studio_job, task_name, paths, request, folder + "/run"
            )
            job.wait(3600)
            ended = time.perf_counter()
            runner.keep_worker_warm(None)
            worker.process.join(10)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            if job.state is not JobState.DONE:
                raise SystemExit(f"seed {seed}: the job ended {job.state.value}: {job.failure}")
            row = dict(job.result)
            row.update(
                {
                    "warm-up wall": pressed - spawned,
                    "S to result wall": ended - pressed,
                    "spawn to result wall": ended - spawned,
                    "worker cpu": (after.ru_utime + after.ru_stime)
                    - (children.ru_utime + children.ru_stime),
                }
            )
        row.update(seed=seed, task=task_name, source=source, budget=budget, drives=drives)
        print(json.dumps(row), flush=True)
        rows.append(row)
    print(
        f"| {task_name}, {source} | success (viol.) | S to result: wall / job cpu s | "
        "warm-up: wall / cpu s | spawn to result: wall / worker cpu s |"
    )
    print("| --- | --- | --- | --- | --- |")
    for row in rows:
        evaluation = row["evaluation"]
        print(
            f"| seed {row['seed']} | {evaluation['success_rate']:.0%} "
            f"({evaluation['violation_rate']:.0%}) | {row['S to result wall']:.1f} / "
            f"{row['job cpu']:.1f} | {row['warm-up wall']:.1f} / {row['warm-up cpu']:.1f} | "
            f"{row['spawn to result wall']:.1f} / {row['worker cpu']:.1f} |"
        )
    return rows


def main() -> None:
    import torch

    from peg_studio.tasks import load_task

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--budget", type=float, default=120.0, help="training seconds (CPU)")
    parser.add_argument("--max-steps", type=int, default=DEFAULT_TIMESTEPS, help="per curve")
    parser.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    parser.add_argument("--rewards", nargs="+", default=["learned", "expert"])
    parser.add_argument("--profile-only", action="store_true")
    parser.add_argument("--no-profile", action="store_true", help="curves only")
    parser.add_argument("--json", help="write every number here")
    parser.add_argument(
        "--studio", metavar="TASK", help="time the studio's quick training of TASK instead"
    )
    parser.add_argument(
        "--source", default="learned", help="--studio's reward source (learned, expert, ...)"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    results: dict[str, Any] = {}
    if args.studio:
        budget = WORLD.budget.presets[QUICK_PRESET]
        results["studio"] = studio(args.studio, args.seeds, STUDIO_DRIVES, budget, args.source)
        if args.json:
            with open(args.json, "w", encoding="utf-8") as handle:
                json.dump(results, handle, indent=2)
        return
    task = load_task(CAR_TASK)
    if not args.no_profile:
        results["profile"] = profile(task, fitted_reward(task, 0)[0])
        for key, value in results["profile"].items():
            print(f"{key:55s} {value:10.1f}")
    if not args.profile_only:
        results["curves"] = {}
        for seed in args.seeds:
            model, starts = fitted_reward(task, seed)
            for name in args.settings:
                for reward in args.rewards:
                    rows = curve(
                        task,
                        model,
                        reward,
                        SETTINGS[name],
                        seed,
                        args.budget,
                        args.max_steps,
                        starts=starts,
                    )
                    results["curves"][f"{name}/{reward}/{seed}"] = rows
        print("| setting | reward | seed | first >= 90 % (steps, wall s, cpu s) | last |")
        print("| --- | --- | --- | --- | --- |")
        for key, rows in results["curves"].items():
            first = next((r for r in rows if r["success"] >= 0.9), None)
            reached = f"{first['steps']}, {first['wall']}, {first['cpu']}" if first else "never"
            last = rows[-1]
            print(
                f"| {key.replace('/', ' | ')} | {reached} | "
                f"{last['success']:.0%} at {last['steps']} steps, {last['cpu']} s cpu, "
                f"{last['wall']} s wall |"
            )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(results, handle, indent=2)


if __name__ == "__main__":
    main()
