"""Ray RLlib PPO on our vector env, with env runners as Ray actors: the way to spread
the world over more cores, or a cluster, than one process has.

Each of the `--env-runners` Ray actors builds one `impala_lm.ImpalaLMVectorEnv` of
`--envs-per-runner` worlds through RLlib's `gym_env_vectorize_mode="vector_entry_point"`
(RLlib calls our creator with `num_envs`, and steps the returned Gymnasium VectorEnv
as is); the learner runs in this driver process. Observations are scaled to float32 in
[0, 1] for RLlib's default CNN encoder.

Local Ray instance (started by this script):

    .venv-examples/bin/python crates/py/examples/rllib_ppo.py --iterations 5

A cluster: install this package (and the same Python, torch and ray) on every node, then

    ray start --head --port=6379                      # on the head node
    ray start --address=HEAD_IP:6379                  # on each other node
    python crates/py/examples/rllib_ppo.py --address auto --env-runners 32

and the env runners are scheduled over the nodes' CPUs.
"""

import argparse
import json
import os
import time

import gymnasium as gym
import numpy as np


class ScaledVector(gym.vector.VectorObservationWrapper):
    """uint8 views → float32 in [0, 1] (RLlib's CNN encoder wants floats)."""

    def __init__(self, env):
        super().__init__(env)
        shape = env.single_observation_space.shape
        self.single_observation_space = gym.spaces.Box(0.0, 1.0, shape, np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, env.num_envs)

    def observations(self, observations):
        return observations.astype(np.float32) * (1.0 / 255.0)


class ScaledSingle(gym.ObservationWrapper):
    """The same scaling for a single env (RLlib builds one to read the spaces)."""

    def __init__(self, env):
        super().__init__(env)
        self.observation_space = gym.spaces.Box(0.0, 1.0, env.observation_space.shape, np.float32)

    def observation(self, observation):
        return observation.astype(np.float32) * (1.0 / 255.0)


def env_creator(config):
    """RLlib's env creator: a vector env when RLlib asks for `num_envs`, else one env."""
    import impala_lm

    task = config.get("task", "smoke")
    if "num_envs" in config:
        return ScaledVector(impala_lm.ImpalaLMVectorEnv(num_envs=config["num_envs"], task=task, threads=1))
    return ScaledSingle(impala_lm.make(task))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--task", default="smoke")
    p.add_argument("--iterations", type=int, default=5)
    p.add_argument("--env-runners", type=int, default=2)
    p.add_argument("--envs-per-runner", type=int, default=4)
    p.add_argument("--batch", type=int, default=1024, help="train batch per iteration (env steps)")
    p.add_argument("--address", default=None, help="Ray cluster address ('auto' for `ray start`)")
    p.add_argument("--out", default="runs/rllib-ppo-smoke")
    args = p.parse_args()

    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.tune.registry import register_env

    os.makedirs(args.out, exist_ok=True)
    runtime_env = {"env_vars": {"OMP_NUM_THREADS": "1"}}
    if args.address:
        ray.init(address=args.address, runtime_env=runtime_env)
    else:
        ray.init(num_cpus=args.env_runners + 1, include_dashboard=False,
                 object_store_memory=400 * 2**20, runtime_env=runtime_env)
    register_env("impala_lm", env_creator)
    config = (
        PPOConfig()
        .environment("impala_lm", env_config={"task": args.task})
        .env_runners(
            num_env_runners=args.env_runners,
            num_envs_per_env_runner=args.envs_per_runner,
            gym_env_vectorize_mode="vector_entry_point",
            num_cpus_per_env_runner=1,
        )
        .learners(num_learners=0)
        .training(
            train_batch_size_per_learner=args.batch,
            minibatch_size=256,
            num_epochs=2,
            lr=2.5e-4,
            entropy_coeff=0.01,
            gamma=0.99,
        )
        .rl_module(model_config=DefaultModelConfig(
            conv_filters=[[16, 8, 4], [32, 4, 2], [32, 3, 2]],
            head_fcnet_hiddens=[256],
        ))
    )
    algo = config.build_algo()
    history, t0 = [], time.time()
    for i in range(args.iterations):
        result = algo.train()
        runners = result.get("env_runners", {})
        row = {
            "iteration": i + 1,
            "seconds": round(time.time() - t0, 1),
            "env_steps_sampled": int(runners.get("num_env_steps_sampled_lifetime", 0)),
            "episodes": int(runners.get("num_episodes_lifetime", 0)),
            "episode_return_mean": runners.get("episode_return_mean"),
        }
        history.append(row)
        print(json.dumps(row), flush=True)
    resources = ray.cluster_resources()
    # What each remote env runner actually steps (and on which host and process).
    envs = algo.env_runner_group.foreach_env_runner(
        lambda r: f"{type(r.env.unwrapped).__name__}(num_envs={r.env.num_envs}) pid {os.getpid()}",
        local_env_runner=False,
    )
    summary = {
        "task": args.task,
        "algorithm": "RLlib PPO (new API stack)",
        "env_runners": args.env_runners,
        "envs_per_runner": args.envs_per_runner,
        "ray": ray.__version__,
        "cluster_cpus": resources.get("CPU"),
        "env_runner_envs": envs,
        "iterations": history,
    }
    with open(os.path.join(args.out, "result.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print(json.dumps(summary))
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
