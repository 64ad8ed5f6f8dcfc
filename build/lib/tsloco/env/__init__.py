"""Cassie RL environments: the rsl-rl ``VecEnv`` and a Gymnasium single env."""

ENV_ID = "tsloco/Cassie-v0"


def register_envs() -> None:
    """Register ``tsloco/Cassie-v0`` with Gymnasium (idempotent)."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(ENV_ID, entry_point="tsloco.env.gym_env:CassieGymEnv", max_episode_steps=None)


register_envs()
