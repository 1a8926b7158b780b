"""Stable-Baselines3's DQN against ours, side by side: env steps per second and time to near-optimal.

Both learn the same task the same way (the book's settings, :func:`portdock.learn.presets.book_config`):

- the same MLP on the same state features (``portdock.learn.networks.state_features``,
  ``"fourier"``), hidden sizes ``hidden``, ReLU, Adam at 1e-3, Huber loss, gradient norm
  clipped at 10, gamma 0.99;
- 16 episodes side by side, 2 gradient steps of a batch of 64 after each step of the
  16 (SB3: ``n_envs=16, train_freq=1, gradient_steps=2``), a replay memory of 10 000,
  learning from step 1 000, a hard target copy every 250 updates (SB3 counts it in env
  steps: ``target_update_interval=2000``), epsilon from 1 to 0.05 over 30% of the budget;
- the same exploration aids: potential-based shaping ``F = gamma Phi(s') - Phi(s)`` with
  the chart potential, exploring starts (uniformly random water cells) and 100-step
  training episodes whose time limit is a truncation (bootstrapped; SB3 does that through
  ``TimeLimit.truncated``). For SB3 a :class:`gymnasium.Wrapper` adds them to our
  :class:`portdock.PortDockingEnv`;
- the same score: every ``--eval-every`` env steps the greedy policy (the argmax of the
  network over every state's features) is scored exactly by
  :class:`portdock.exact.evaluation.Scorer` on the unshaped env from the map's own starts; a run
  counts as near-optimal at the third near-optimal evaluation in a row, and stops there.

SB3's DQN is plain DQN (uniform replay, eq. (3) target), so the like-for-like row is ours
with ``target="dqn", prioritized=False``; ours with Double DQN + PER (the book's default)
is shown too, and finally each of the two with all seeds stacked in one
:class:`portdock.learn.dqn.DQN` (one batched network call per step for every seed; it stops
once every seed counts), against SB3 training the same seeds one after another. Seconds are ``train s`` (collecting and learning; evaluations excluded),
``wall s`` (evaluations included) and ``CPU s`` (the process's CPU time, less sensitive to
other programs on the cores). Torch runs on ``--threads`` threads for both (default 1).

SB3 is not a dependency of portdock. Install it into a throwaway venv that sees the
project's packages (see ``requirements-bench.txt``)::

    python3 -m venv .venv-bench
    echo "$PWD/.venv/lib/python3.11/site-packages" \\
        > .venv-bench/lib/python3.11/site-packages/zz_portdock.pth
    .venv-bench/bin/pip install -r requirements-bench.txt
    .venv-bench/bin/python benchmarks/vs_sb3.py            # 5 seeds, training harbour
    .venv-bench/bin/python benchmarks/vs_sb3.py --quick    # 1 seed
    .venv-bench/bin/python benchmarks/vs_sb3.py --port bundled --max-steps 200000

Nothing is asserted, since timings depend on the machine.
"""

from __future__ import annotations

import argparse
import sys
import time

import gymnasium as gym
import numpy as np
import torch

import portdock
from portdock import world, stats
from bench import TimedScorer, censored_median, censored_summary, header, load
from bench import run_outcome as outcome
from bench import table as table_text
from portdock.learn.dqn import DQN
from portdock.learn.presets import book_config
from portdock.learn.shaping import chart_potential, distance_potential
from portdock.exact.evaluation import CONSECUTIVE, Scorer
from portdock.learn.networks import state_features


WIND = "medium"
TARGET_SPEEDUP = 5.0  # ours vs SB3, wall clock to near-optimal (the target set; not checked)
#: What to do without SB3: the install steps of this script's docstring.
INSTALL = ("stable-baselines3 is not installed in this interpreter ({exe}). It is kept out of the project's "
           ".venv; install it into a throwaway venv that sees the project's packages:\n\n"
           + __doc__[__doc__.index("    python3 -m venv"):__doc__.index("benchmarks/vs_sb3.py", __doc__.index("    python3 -m venv")) + 20] + "\n")


def import_sb3():
    """``stable_baselines3``, or exit with the install instructions."""
    try:
        import stable_baselines3
    except ImportError:
        sys.exit(INSTALL.format(exe=sys.executable))
    return stable_baselines3


class ShapedPortEnv(gym.Wrapper):
    """Our env as SB3 trains on it: feature observations, shaped reward, exploring starts.

    Wraps a :class:`portdock.PortDockingEnv` with ``observation="index"``. Observations
    are ``features[state]``; the reward is the env's plus ``gamma Phi(s') - Phi(s)``, with
    ``Phi(s') = 0`` after termination (as :meth:`portdock.learn.dqn.DQN.collect`); each episode
    starts on a uniformly random state of ``starts``. Put a ``TimeLimit`` outside it.
    """

    def __init__(self, env, features: np.ndarray, potential: np.ndarray, gamma: float, starts: np.ndarray):
        super().__init__(env)
        self.features, self.potential, self.gamma, self.starts = features, potential, gamma, starts
        self.observation_space = gym.spaces.Box(-1.0, 1.0, shape=(features.shape[1],), dtype=np.float32)
        self._rng = np.random.default_rng()
        self.state = None

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        start = self.env.unwrapped.model.cell(self.starts[self._rng.integers(len(self.starts))])
        state, info = self.env.reset(seed=seed, options={"start": start})
        self.state = state
        return self.features[state], info

    def step(self, action):
        state, reward, terminated, truncated, info = self.env.step(int(action))
        shaped = reward + self.gamma * self.potential[state] * (not terminated) - self.potential[self.state]
        self.state = state
        return self.features[state], float(shaped), terminated, truncated, info


def make_env(port: str):
    port_map = world.training_harbour() if port == "harbour" else world.bundled()
    return portdock.PortDockingEnv(port_map, wind=WIND)


# -- ours ----------------------------------------------------------------------------
def run_ours(port: str, cfg, seed: int) -> dict:
    env = make_env(port)
    timed = TimedScorer(Scorer(env, horizon=cfg.max_episode_steps))  # training's own scoring path, timed
    agent = DQN(env, cfg, seeds=[seed], scorer=timed)
    timed.start()
    agent.run(progress=False, stop_when_near_optimal=True)
    marks, c0 = timed.marks, timed.c0
    train_cpu = time.process_time() - c0 - timed.eval_cpu
    h = agent.histories[0]
    out = outcome(h["eval/step"], h["eval/updates"], h["eval/score"], h["eval/near_optimal"], marks,
                  h["eval/seconds"], agent.step)
    out.update(sps=agent.step / agent.seconds, cpu_sps=agent.step / train_cpu, load=load())
    return out


def run_ours_stacked(port: str, cfg, seeds: list[int]) -> dict:
    """All ``seeds`` in one DQN object (one batched network call per step for all of them)."""
    agent = DQN(make_env(port), cfg, seeds=seeds)
    w0, c0 = time.perf_counter(), time.process_time()
    agent.run(progress=False, stop_when_near_optimal=True)
    steps, reached = stats.steps_to_threshold(agent.histories, consecutive=CONSECUTIVE)
    return {"reached": int(reached.sum()), "steps": agent.step, "wall_s": time.perf_counter() - w0,
            "cpu_s": time.process_time() - c0, "train_s": agent.seconds, "load": load(),
            "member_steps": [int(s) if r else None for s, r in zip(steps, reached)]}


# -- Stable-Baselines3 ---------------------------------------------------------------
def run_sb3(port: str, cfg, seed: int) -> dict:
    import_sb3()
    from stable_baselines3 import DQN as SB3DQN
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv

    score_env = make_env(port)
    model = score_env.model
    features = state_features(model, cfg.features)
    potential_fn = chart_potential if cfg.potential == "chart" else distance_potential
    potential = cfg.shaping * potential_fn(model, cfg.gamma) if cfg.shaping else np.zeros(model.n_states)
    starts = model.water_states() if cfg.exploring_starts else model.start_states()
    scorer = Scorer(score_env, horizon=cfg.max_episode_steps)

    def make():
        inner = ShapedPortEnv(make_env(port), features, potential, cfg.gamma, starts)
        return gym.wrappers.TimeLimit(inner, cfg.train_episode_steps or cfg.max_episode_steps)

    vec = DummyVecEnv([make for _ in range(cfg.n_envs)])
    sb3 = SB3DQN(
        "MlpPolicy", vec, learning_rate=cfg.learning_rate, buffer_size=cfg.buffer_size,
        learning_starts=cfg.learning_starts, batch_size=cfg.batch_size, tau=1.0, gamma=cfg.gamma,
        train_freq=(1, "step"), gradient_steps=cfg.updates_per_iteration,
        target_update_interval=cfg.target_update_period * cfg.n_envs // cfg.updates_per_iteration,
        exploration_fraction=cfg.epsilon_fraction, exploration_initial_eps=cfg.epsilon_start,
        exploration_final_eps=cfg.epsilon_end, max_grad_norm=cfg.max_grad_norm,
        policy_kwargs={"net_arch": list(cfg.hidden), "activation_fn": torch.nn.ReLU},
        seed=seed, device="cpu", verbose=0,
    )
    feats = torch.as_tensor(features)
    rec = {"step": [], "updates": [], "hits": [], "scores": [], "train": [], "marks": []}

    class Evaluate(BaseCallback):
        """Scores SB3's greedy policy every ``eval_every`` env steps; stops once it counts."""

        def _on_training_start(self):
            self.w0, self.c0 = time.perf_counter(), time.process_time()
            self.eval_wall, self.eval_cpu, self.next_eval, self.run = 0.0, 0.0, cfg.eval_every, 0

        def _on_step(self) -> bool:
            if self.num_timesteps < self.next_eval:
                return True
            self.next_eval += cfg.eval_every
            w, c = time.perf_counter(), time.process_time()
            with torch.no_grad():
                policy = sb3.q_net(feats).argmax(dim=1).numpy()
            result = scorer(policy)
            w1 = time.perf_counter()
            self.eval_wall += w1 - w
            self.eval_cpu += time.process_time() - c
            rec["step"].append(self.num_timesteps)
            rec["updates"].append(sb3._n_updates)
            rec["hits"].append(result.near_optimal)
            rec["scores"].append(result.score)
            rec["train"].append(w1 - self.w0 - self.eval_wall)
            rec["marks"].append((w1 - self.w0, time.process_time() - self.c0))
            self.run = self.run + 1 if result.near_optimal else 0
            return self.run < CONSECUTIVE

    callback = Evaluate()
    sb3.learn(total_timesteps=cfg.total_steps, callback=callback)
    train_wall = time.perf_counter() - callback.w0 - callback.eval_wall
    train_cpu = time.process_time() - callback.c0 - callback.eval_cpu
    out = outcome(rec["step"], rec["updates"], rec["scores"], rec["hits"], rec["marks"], rec["train"],
                  sb3.num_timesteps)
    out.update(sps=sb3.num_timesteps / train_wall, cpu_sps=sb3.num_timesteps / train_cpu, load=load())
    return out


def sb3_env_rate(port: str, cfg, n_calls: int = 1_000) -> tuple[float, float]:
    """Env steps per wall and per CPU second of SB3's training envs alone, random actions."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    model = make_env(port).model
    features = state_features(model, cfg.features)
    potential = chart_potential(model, cfg.gamma)

    def make():
        inner = ShapedPortEnv(make_env(port), features, potential, cfg.gamma, model.water_states())
        return gym.wrappers.TimeLimit(inner, cfg.train_episode_steps or cfg.max_episode_steps)

    vec = DummyVecEnv([make for _ in range(cfg.n_envs)])
    vec.seed(0)
    vec.reset()
    actions = np.random.default_rng(0).integers(0, 4, (n_calls, cfg.n_envs))
    w, c = time.perf_counter(), time.process_time()
    for a in actions:
        vec.step(a)
    n = n_calls * cfg.n_envs
    return n / (time.perf_counter() - w), n / (time.process_time() - c)


# -- the report ------------------------------------------------------------------------
def cell(runs, key, kind):
    """``median [min-max]`` of ``key`` over the runs that got there (the others count as longest)."""
    return censored_summary([r[key] if r["reached"] else None for r in runs], kind)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 seed")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 for each learner (default 5)")
    parser.add_argument("--port", choices=("harbour", "bundled"), default="harbour",
                        help="the training harbour (default) or the bundled marina")
    parser.add_argument("--max-steps", type=int, default=60_000, help="env-step budget per run (default 60 000)")
    parser.add_argument("--eval-every", type=int, default=1_000, help="env steps between evaluations")
    parser.add_argument("--hidden", default="64,64", help="MLP hidden sizes for both (default the book's 64,64)")
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads for both (default 1)")
    parser.add_argument("--no-per", action="store_true", help="skip ours with Double DQN + PER")
    parser.add_argument("--no-stacked", action="store_true", help="skip ours with all seeds stacked in one DQN")
    args = parser.parse_args(argv)
    sb3 = import_sb3()
    torch.set_num_threads(args.threads)
    seeds = list(range(1 if args.quick and args.seeds == 5 else args.seeds))
    hidden = tuple(int(h) for h in args.hidden.split(",") if h)
    cfg = book_config(total_steps=args.max_steps, eval_every=args.eval_every, hidden=hidden,
                      target="dqn", prioritized=False)
    env = make_env(args.port)
    print(header(packages=f"stable-baselines3 {sb3.__version__}, gymnasium {gym.__version__}"))
    print(f"map     : {env.model.port_map.name} {env.model.shape[0]}x{env.model.shape[1]}, "
          f"{len(env.model.water_states())} water cells, wind {WIND}")
    print(f"config  : book_config(total_steps={cfg.total_steps:,}, eval_every={cfg.eval_every:,}, hidden={hidden}); "
          f"{cfg.n_envs} envs, batch {cfg.batch_size}, {cfg.updates_per_iteration} updates per step of the envs, "
          f"buffer {cfg.buffer_size:,}, target every {cfg.target_update_period} updates, shaping {cfg.shaping} "
          f"({cfg.potential}), exploring starts, {cfg.train_episode_steps}-step training episodes")
    print(f"counts  : near-optimal at {CONSECUTIVE} evaluations in a row; seeds {seeds}\n", flush=True)

    learners = [("SB3 DQN", lambda s: run_sb3(args.port, cfg, s)),
                ("ours DQN", lambda s: run_ours(args.port, cfg, s))]
    if not args.no_per:
        per = book_config(total_steps=args.max_steps, eval_every=args.eval_every, hidden=hidden)
        learners.append(("ours Double DQN + PER", lambda s: run_ours(args.port, per, s)))
    table = {}
    for seed in seeds:  # interleaved, so a change in the machine's load hits every learner alike
        for name, fn in learners:
            r = fn(seed)
            table.setdefault(name, []).append(r)
            what = (f"near-optimal at {r['step']:,} steps, {r['updates']:,} updates, train {r['train_s']:.1f} s, "
                    f"wall {r['wall_s']:.1f} s, CPU {r['cpu_s']:.1f} s" if r["reached"] else
                    f"not reached within {r['end_step']:,} steps; best worst-start score {r['best']:.3f} at "
                    f"{r['best_step']:,}")
            print(f"  {name:<22} seed {seed}: {what}; {r['sps']:,.0f} env steps/s ({r['cpu_sps']:,.0f} per CPU s)  "
                  f"[load {r['load']}]", flush=True)

    print(f"\nmedian [min-max] over {len(seeds)} seed(s); n.r. = not reached; steps/s = training env steps per "
          f"train second over the whole run (per CPU second: the same over the process's CPU time)")
    rows = []
    for name, runs in table.items():
        sps = [r["sps"] for r in runs]
        sps_cell = f"{np.median(sps):,.0f}" + (f" [{min(sps):,.0f}-{max(sps):,.0f}]" if len(runs) > 1 else "")
        loads = sorted({r["load"] for r in runs}, key=float)
        cpu_sps = f"{np.median([r['cpu_sps'] for r in runs]):,.0f}"
        rows.append((name, f"{sum(r['reached'] for r in runs)}/{len(runs)}", sps_cell, cpu_sps,
                     *(cell(runs, key, kind) for key, kind in (("step", "int"), ("updates", "int"), ("train_s", "s"),
                                                               ("wall_s", "s"), ("cpu_s", "s"))),
                     f"{loads[0]}-{loads[-1]}"))
    print(table_text(rows, ["learner", "reached", "env steps/s", "per CPU s", "env steps", "updates", "train s",
                            "wall s", "CPU s", "load"]))

    sb, ours = table["SB3 DQN"], table["ours DQN"]
    if len(seeds) > 1 and not args.no_stacked:
        stacked_runs = [("ours DQN", cfg)] + ([] if args.no_per else [("ours Double DQN + PER", per)])
        for name, run_cfg in stacked_runs:
            stacked = run_ours_stacked(args.port, run_cfg, seeds)
            M = len(seeds)
            print(f"\n{name}, seeds {seeds} stacked in one DQN object (stops once all count): "
                  f"{stacked['reached']}/{M} count, at steps {stacked['member_steps']}; {stacked['steps']:,} steps per "
                  f"seed, train {stacked['train_s']:.1f} s, wall {stacked['wall_s']:.1f} s, CPU {stacked['cpu_s']:.1f} s "
                  f"in all  [load {stacked['load']}]")
            if stacked["reached"] == M and all(r["reached"] for r in sb):
                for key, what in (("wall_s", "wall"), ("cpu_s", "CPU")):
                    total = sum(r[key] for r in sb)
                    print(f"  {M} seeds to near-optimal, {what}: SB3 DQN one after another {total:.1f} s, {name} "
                          f"stacked {stacked[key]:.1f} s: {total / stacked[key]:.1f}x")
    rate, cpu_rate = sb3_env_rate(args.port, cfg)
    print(f"\nSB3's {cfg.n_envs} training envs alone (our PortDockingEnv + shaping wrapper + TimeLimit in a "
          f"DummyVecEnv), random actions: {rate:,.0f} env steps/s ({cpu_rate:,.0f} per CPU s)  [load {load()}]")
    for key, what in (("sps", "wall"), ("cpu_sps", "CPU")):
        print(f"throughput (env steps per {what} second, median): ours DQN / SB3 DQN = "
              f"{np.median([r[key] for r in ours]) / np.median([r[key] for r in sb]):.1f}x")
    for key, what in (("wall_s", "wall clock"), ("cpu_s", "CPU time")):
        a = censored_median([r[key] if r["reached"] else None for r in sb])
        for name in [n for n in table if n != "SB3 DQN"]:
            b = censored_median([r[key] if r["reached"] else None for r in table[name]])
            if np.isfinite(a) and np.isfinite(b):
                ratio = a / b
                verdict = "met" if ratio >= TARGET_SPEEDUP else "NOT met"
                print(f"to near-optimal, {what} (median): SB3 DQN {a:.1f} s, {name} {b:.1f} s: {ratio:.1f}x "
                      f"(target >= {TARGET_SPEEDUP:.0f}x: {verdict})")
            else:
                print(f"to near-optimal, {what} (median): SB3 DQN {'n.r.' if not np.isfinite(a) else f'{a:.1f} s'}, "
                      f"{name} {'n.r.' if not np.isfinite(b) else f'{b:.1f} s'}: no ratio")


if __name__ == "__main__":
    main()
