"""rsl-rl runners that also checkpoint the environment's own state (e.g. its terrain curriculum)."""

from __future__ import annotations

from rsl_rl.runners import OnPolicyRunner


class EnvStateOnPolicyRunner(OnPolicyRunner):
    """OnPolicyRunner whose checkpoints carry ``env.state_dict()`` under ``infos["env_state"]``.

    Envs without ``state_dict``/``load_state_dict`` behave as with the plain runner. ``load`` restores the
    env state, so ``--resume`` continues the curriculum where the checkpoint left it.
    """

    def save(self, path: str, infos: dict | None = None) -> None:
        infos = dict(infos or {})
        if hasattr(self.env, "state_dict"):
            infos["env_state"] = self.env.state_dict()
        super().save(path, infos)

    def load(self, path: str, load_cfg: dict | None = None, strict: bool = True,
             map_location: str | None = None) -> dict:
        infos = super().load(path, load_cfg, strict, map_location) or {}
        if "env_state" in infos and hasattr(self.env, "load_state_dict"):
            self.env.load_state_dict(infos["env_state"])
        return infos
