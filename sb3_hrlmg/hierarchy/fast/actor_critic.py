"""SB3's DDPG/TD3 gradient steps for a goal level, with the training phase's shared work done once.

An Ant level's phase is 80 updates of batch 1024 after every episode, and on a CPU those updates
were about half of a training run's time (48% of a four-rooms run's samples, more than the physics:
the results page, ablation P1; 14-17 ms of CPU per update through ``TD3.train``). Most of an update is the
arithmetic of its five MLP passes and their gradients; :func:`actor_critic_updates` keeps that and
removes the rest:

* the phase's minibatches are drawn in one call and their features (the extractors of the levels
  have no parameters: a concatenation, or one-hot cells) computed once, then sliced per update;
* the actor's loss is differentiated for the actor's parameters only (``torch.autograd.grad``), not
  also for the critic's, whose gradient ``TD3.train`` computes there and discards;
* the target networks' Polyak update is two ``torch._foreach`` calls per network instead of a
  Python loop over the parameters (the same operations as ``polyak_update``).

The updates are ``TD3.train``'s, in the same order and with the same floating-point operations: given
the same minibatches and optimizers the parameters come out bit for bit the same
(``tests/test_actor_critic_update.py``). :func:`supports_actor_critic_updates` names the models it
handles; the others take ``TD3.train``.
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from torch import nn
from torch.nn import functional as F

from sb3_hrlmg.hierarchy.policies import BoundedContinuousCritic


def supports_actor_critic_updates(model: TD3) -> bool:
    """Whether :func:`actor_critic_updates` computes ``model``'s ``TD3.train`` (DDPG included).

    The features extractors of actor, critic and their targets must have no trainable parameters
    (they are computed once per phase), and the networks no batch-norm statistics.
    """
    policy = model.policy
    modules = (policy.actor, policy.actor_target, policy.critic, policy.critic_target)
    if any(parameter.requires_grad for module in modules for parameter in module.features_extractor.parameters()):
        return False
    statistics = (model.actor_batch_norm_stats, model.critic_batch_norm_stats)
    return not any(len(tensors) for tensors in statistics)


def _polyak(targets: list[th.Tensor], sources: list[th.Tensor], tau: float) -> None:
    """``polyak_update``'s ``target = (1 - tau) * target + tau * source``, per list in two calls."""
    th._foreach_mul_(targets, 1.0 - tau)
    th._foreach_add_(targets, sources, alpha=tau)


def actor_critic_updates(
    model: TD3, data: DictReplayBufferSamples, gradient_steps: int, batch_size: int, action_l2: float = 0.0
) -> tuple[th.Tensor, th.Tensor]:
    """``TD3.train``'s ``gradient_steps`` updates of ``model`` on the rows of ``data``, ``batch_size``
    rows per update (``data`` holds ``gradient_steps * batch_size`` rows, in update order).

    ``action_l2 > 0`` adds ``action_l2`` times the mean squared proposed action (the actor's tanh output,
    in ``[-1, 1]``) to the actor's loss, as the DDPG of OpenAI's HER baselines does against saturated,
    bang-bang actions; 0 computes ``TD3.train``'s loss exactly.

    Counts ``model._n_updates``; :func:`record_actor_critic_losses` logs what it returns, the critic
    losses ``(gradient_steps,)`` and the actor losses ``(n_actor_updates,)``.
    """
    policy = model.policy
    actor, actor_target, critic, critic_target = policy.actor, policy.actor_target, policy.critic, policy.critic_target
    with th.no_grad():
        # (k * b, n_features) each; every extractor is parameter-free, so computing them here is the
        # same as computing them per minibatch
        actor_features = actor.extract_features(data.observations, actor.features_extractor)
        critic_features = critic.extract_features(data.observations, critic.features_extractor)
        next_actor_features = actor_target.extract_features(data.next_observations, actor_target.features_extractor)
        next_critic_features = critic_target.extract_features(data.next_observations, critic_target.features_extractor)
    bound = critic._bound if isinstance(critic, BoundedContinuousCritic) else nn.Identity()
    target_bound = critic_target._bound if isinstance(critic_target, BoundedContinuousCritic) else nn.Identity()
    actor_parameters = list(actor.parameters())
    pairs: list[tuple[list[th.Tensor], list[th.Tensor]]] = [
        (list(critic_target.parameters()), list(critic.parameters())),
        (list(actor_target.parameters()), list(actor_parameters)),
    ]
    critic_losses = th.empty(gradient_steps)
    actor_losses: list[th.Tensor] = []
    for step in range(gradient_steps):
        model._n_updates += 1
        rows = slice(step * batch_size, (step + 1) * batch_size)
        actions = data.actions[rows]  # (b, action_dim)
        with th.no_grad():
            next_actions = actor_target.mu(next_actor_features[rows])  # (b, action_dim)
            if draws_target_noise(model):
                noise = actions.clone().normal_(0, model.target_policy_noise)
                next_actions = next_actions + noise.clamp(-model.target_noise_clip, model.target_noise_clip)
            next_actions = next_actions.clamp(-1, 1)
            next_input = th.cat([next_critic_features[rows], next_actions], dim=1)
            next_q_values = th.cat([target_bound(q_net(next_input)) for q_net in critic_target.q_networks], dim=1)
            next_q_values, _ = th.min(next_q_values, dim=1, keepdim=True)  # (b, 1)
            targets = data.rewards[rows] + (1 - data.dones[rows]) * model.gamma * next_q_values  # (b, 1)
        current_input = th.cat([critic_features[rows], actions], dim=1)
        critic_loss = sum(F.mse_loss(bound(q_net(current_input)), targets) for q_net in critic.q_networks)
        assert isinstance(critic_loss, th.Tensor)
        critic.optimizer.zero_grad()
        critic_loss.backward()
        critic.optimizer.step()
        critic_losses[step] = critic_loss.detach()
        if model._n_updates % model.policy_delay == 0:
            proposed = actor.mu(actor_features[rows])  # (b, action_dim)
            actor_loss = -bound(critic.q_networks[0](th.cat([critic_features[rows], proposed], dim=1))).mean()
            if action_l2 > 0:
                actor_loss = actor_loss + action_l2 * proposed.pow(2).mean()
            actor.optimizer.zero_grad()
            gradients = th.autograd.grad(actor_loss, actor_parameters)
            for parameter, gradient in zip(actor_parameters, gradients, strict=True):
                parameter.grad = gradient
            actor.optimizer.step()
            actor_losses.append(actor_loss.detach())
            with th.no_grad():
                for targets_list, sources in pairs:
                    _polyak(targets_list, sources, model.tau)
    actor_loss_values = th.stack(actor_losses) if actor_losses else th.empty(0)
    return critic_losses, actor_loss_values


def record_actor_critic_losses(model: TD3, critic_losses: th.Tensor, actor_losses: th.Tensor) -> None:
    """Log a phase's updates as ``TD3.train`` does: the update count, the mean critic loss and the mean
    actor loss (where the actor was updated), from :func:`actor_critic_updates`' losses."""
    model.logger.record("train/n_updates", model._n_updates, exclude="tensorboard")
    if len(actor_losses):
        model.logger.record("train/actor_loss", float(np.mean(actor_losses.numpy().astype(np.float64))))
    model.logger.record("train/critic_loss", float(np.mean(critic_losses.numpy().astype(np.float64))))


def draws_target_noise(model: TD3) -> bool:
    """Whether ``model``'s updates draw target policy noise from torch's generator: TD3's. DDPG (SB3's
    ``target_noise_clip=0``) clips its noise to zero, so :func:`actor_critic_updates` adds none and
    draws none: the same parameters as ``TD3.train``, and updates that may run beside another
    learner's without taking its draws (:mod:`sb3_hrlmg.hierarchy.training_threads`)."""
    return model.target_policy_noise > 0 and model.target_noise_clip > 0
