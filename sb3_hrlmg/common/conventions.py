"""SB3 calling conventions that every algorithm of the package accepts besides its own.

* :func:`env_and_policy`: the constructors take the environment first (``HRLMG(env)``,
  ``QLearning(env)``) and also SB3's positional order ``(policy, env)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv


def names_policy(value: object, policy_aliases: Mapping[str, type]) -> bool:
    """Whether a constructor argument names a policy rather than an environment.

    A policy is one of ``policy_aliases``, another SB3 policy name such as "MlpPolicy" (SB3 then
    refuses it by name, which is clearer than "environment MlpPolicy not found"), or a policy class.
    Environment ids are versioned (``-v0``), so none ends in "Policy" by accident.
    """
    if isinstance(value, str):
        return value in policy_aliases or (value.endswith("Policy") and "-v" not in value)
    # a policy class: an SB3 one, or one of the algorithm's own (a hierarchy's policy container)
    return isinstance(value, type) and (
        issubclass(value, BasePolicy) or any(issubclass(value, alias) for alias in policy_aliases.values())
    )


def env_and_policy(env: Any, policy: Any, policy_aliases: Mapping[str, type]) -> tuple[GymEnv | str | None, Any]:
    """The constructor's ``(env, policy)``, also when they come in SB3's positional order ``(policy, env)``.

    The package's form is ``Algorithm(env)`` (``policy`` keeps its default); SB3's is
    ``Algorithm("MultiInputPolicy", env)``: the first argument names a policy (:func:`names_policy`),
    so the second is the environment, and no environment when it also names a policy (the default,
    as in ``Algorithm("MultiInputPolicy")``).

    :param env: the constructor's first argument.
    :param policy: its second.
    :param policy_aliases: the algorithm's policy names (``policy_aliases``).
    :return: ``(env, policy)`` in the package's order.
    """
    if not names_policy(env, policy_aliases):
        return env, policy
    return (None if names_policy(policy, policy_aliases) else policy), env
