"""What several commands share: the policy spec's help, the video suffixes, the default
policy and the one way from a spec to a policy and its env."""

from __future__ import annotations

VIDEO_SUFFIXES = (".gif", ".mp4", ".png")
POLICY_SPEC = ("a planner, a shipped model (height, height_hallway, ...; heightnav models "
               "lists them), a model file (.npz), untrained:<network>, or a checkpoint file")
RUNTIME_HELP = ("how a trained network runs: torch, numpy (the NumPy runtime, model files "
                "only) or auto (torch where installed, else numpy)")


def default_policy() -> str:
    """The shipped HEIGHT, or the goal seeker in a checkout without weights."""
    from ..modelfile import shipped_model

    return "height" if shipped_model("height") is not None else "goal_seeker"


def policy_and_env(spec: str, scenario: str, overrides: list[str] | None,
                    runtime: str = "auto"):
    """A registered policy name or a checkpoint path -> (policy, batch-of-one env, label):
    the label names a shipped model by its name (height_robust), not its network's."""
    from ..policies.spec import resolve

    r = resolve(spec, scenario, overrides, runtime=runtime)
    return r.policy, r.env, r.label
