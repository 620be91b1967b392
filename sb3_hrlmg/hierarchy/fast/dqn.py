"""A DQN goal level's training phase: SB3's ``DQN.train`` updates, with the phase's shared work done once.

A level trains in phases of ``k`` updates of ``b`` rows, and its target network stays fixed within a
phase (it is copied after it), so the phase's ``k * b`` rows are drawn in one call and their TD targets
computed before the updates (:func:`td_targets`, or :func:`numpy_phase_inputs` for one-hot cell
inputs). Each update is then ``DQN.train``'s: the Huber loss of the taken actions' Q-values against the
targets, the gradient's norm clipped (``clip_grad_norm_``), one step of the optimizer. Two paths
compute it, one per purpose:

* :func:`numpy_dqn_updates`, the levels' path on the CPU (:func:`supports_numpy_dqn_updates`: SB3's
  ReLU MLP under a plain Adam). A maze level's update is small (a 3 x 64 MLP on a batch of 256), so
  through torch its cost is per-call overhead, not arithmetic (autograd's graph and engine, module
  calls, ``Adam.step``'s loop over eight parameters); numpy computes the gradient by hand and Adam's
  step on one flat buffer, equal to SB3's to float rounding.
* :func:`autograd_dqn_updates`, for every other network, optimizer or device (a learned features
  extractor included): SB3's update through autograd and the optimizer, bit for bit.

SB3's ``DQN.train`` itself is the reference both are tested against (``tests/test_discrete_subgoals.py``,
``tests/test_dqn_update.py``); ``GoalLevel._train_dqn`` picks the path.
"""

from __future__ import annotations

import math

import numpy as np
import torch as th
from stable_baselines3 import DQN
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.dqn.policies import QNetwork
from torch import nn

from sb3_hrlmg.hierarchy.fast.encoding import CellOneHotExtractor
from sb3_hrlmg.hierarchy.fast.numpy_mlp import single_thread_blas
from sb3_hrlmg.hierarchy.policies import BoundedQNetwork, MaskedQNetwork
from sb3_hrlmg.hierarchy.training_threads import TrainingJob


def _mlp_layers(network: nn.Module) -> list[nn.Linear] | None:
    """The ``Linear`` layers of SB3's MLP ``Linear, ReLU, Linear, ..., ReLU, Linear`` (``create_mlp``
    with ``nn.ReLU`` and biases), or ``None`` for any other network."""
    if not isinstance(network, nn.Sequential) or len(network) % 2 != 1:
        return None
    layers = list(network)
    linears = layers[0::2]
    if not all(type(layer) is nn.Linear and layer.bias is not None for layer in linears):
        return None
    if not all(type(layer) is nn.ReLU for layer in layers[1::2]):
        return None
    return linears  # type: ignore[return-value]


def _flat_adam_state(
    parameters: list[th.Tensor], states: list[dict]
) -> tuple[th.Tensor, th.Tensor, th.Tensor, th.Tensor]:
    """Copies of the parameters and of Adam's state, one flat buffer each: ``(n_params,)`` parameters,
    first and second moments, and the ``()`` step count (zeros and step 0 before Adam's lazy
    initialisation)."""
    with th.no_grad():
        flat_parameters = th.cat([parameter.reshape(-1) for parameter in parameters])
        if not states[0]:
            scalar_dtype = th.float64 if th.get_default_dtype() == th.float64 else th.float32
            zeros = th.zeros_like(flat_parameters)
            return flat_parameters, zeros, zeros.clone(), th.tensor(0.0, dtype=scalar_dtype)
        flat_exp_avg = th.cat([state["exp_avg"].reshape(-1) for state in states])
        flat_exp_avg_sq = th.cat([state["exp_avg_sq"].reshape(-1) for state in states])
        return flat_parameters, flat_exp_avg, flat_exp_avg_sq, states[0]["step"].clone()


def _store_adam_state(
    parameters: list[th.Tensor],
    states: list[dict],
    flat_parameters: th.Tensor,
    flat_exp_avg: th.Tensor,
    flat_exp_avg_sq: th.Tensor,
    step: th.Tensor,
) -> None:
    """Write the flat buffers of :func:`_flat_adam_state` back, as ``Adam.step`` leaves its state."""
    sizes = [parameter.numel() for parameter in parameters]
    fresh = not states[0]
    with th.no_grad():
        for parameter, view in zip(parameters, flat_parameters.split(sizes), strict=True):
            parameter.copy_(view.view_as(parameter))
        exp_avgs, exp_avg_sqs = flat_exp_avg.split(sizes), flat_exp_avg_sq.split(sizes)
        for parameter, state, exp_avg, exp_avg_sq in zip(parameters, states, exp_avgs, exp_avg_sqs, strict=True):
            if fresh:
                state["step"] = step.clone()
                state["exp_avg"] = exp_avg.view_as(parameter).clone()
                state["exp_avg_sq"] = exp_avg_sq.view_as(parameter).clone()
            else:
                state["step"].copy_(step)
                state["exp_avg"].copy_(exp_avg.view_as(parameter))
                state["exp_avg_sq"].copy_(exp_avg_sq.view_as(parameter))


def supports_numpy_dqn_updates(network: nn.Module, optimizer: th.optim.Optimizer) -> bool:
    """Whether :func:`numpy_dqn_updates` computes ``optimizer``'s updates of ``network``.

    ``network`` must be SB3's ReLU MLP with biases whose parameters (all trainable, on the CPU in
    float32 or float64) are the trainable parameters of ``optimizer``, a plain ``th.optim.Adam`` (one
    parameter group, a float learning rate, no AMSGrad, maximize, fused, capturable, differentiable or
    decoupled weight decay variant) whose state is empty or at the same step for every parameter.
    """
    linears = _mlp_layers(network)
    if linears is None or type(optimizer) is not th.optim.Adam or len(optimizer.param_groups) != 1:
        return False
    group = optimizer.param_groups[0]
    flags = ("amsgrad", "maximize", "fused", "capturable", "differentiable", "decoupled_weight_decay")
    if any(group.get(flag) for flag in flags) or not isinstance(group["lr"], float):
        return False
    parameters = [parameter for layer in linears for parameter in (layer.weight, layer.bias)]
    if not all(parameter.requires_grad for parameter in parameters):
        return False
    if {(parameter.dtype, parameter.device.type) for parameter in parameters} not in (
        {(th.float32, "cpu")},
        {(th.float64, "cpu")},
    ):
        return False
    # parameters of the optimizer outside the network (a frozen features extractor's) get no gradient
    trainable = {id(parameter) for parameter in group["params"] if parameter.requires_grad}
    if trainable != {id(parameter) for parameter in parameters}:
        return False
    states = [optimizer.state.get(parameter, {}) for parameter in parameters]
    if not any(states):
        return True
    if not all(set(state) == {"step", "exp_avg", "exp_avg_sq"} for state in states):
        return False
    return len({float(state["step"]) for state in states}) == 1


def numpy_dqn_updates(
    network: nn.Sequential,
    optimizer: th.optim.Optimizer,
    features: th.Tensor,
    actions: th.Tensor,
    targets: th.Tensor,
    batch_size: int,
    max_grad_norm: float,
) -> th.Tensor:
    """SB3's DQN update of ``network`` on the consecutive minibatches of ``batch_size`` rows, in numpy; their losses.

    Each update is ``DQN.train``'s: the Huber loss of the taken actions' Q-values against ``targets``,
    the gradient's norm clipped to ``max_grad_norm`` (``clip_grad_norm_``), one step of ``optimizer``.
    The gradient is computed by hand, with the operations autograd runs for the ``Linear`` and
    ``ReLU`` layers, the gather and the Huber loss; the parameters, their gradients and Adam's moments
    are views of one flat buffer each, so that the clipping scales one array and Adam's step (torch's
    single-tensor formula) is one array's step: both are elementwise, hence the same numbers as per
    parameter. On networks this small a torch call costs more than its arithmetic (a few
    microseconds of dispatch each, about 40 calls per update); numpy's calls cost less, and the
    matrix products go to the same kind of BLAS kernel. The results differ from torch's by rounding
    only (the order of a reduction, a fused multiply-add).

    The parameters and the optimizer's state are copied into the buffers once per call and back
    after it, as ``Adam.step`` leaves them; the parameters' ``.grad`` stay ``None``, and module or
    optimizer hooks are not called (the levels' networks have none). The caller checks
    :func:`supports_numpy_dqn_updates` first and holds numpy's BLAS on one thread (the products are
    too small to split).

    :param network: the Q-network's MLP (``QNetwork.q_net``), from features to Q-values.
    :param optimizer: its Adam optimizer (:func:`supports_numpy_dqn_updates`); its state is read and
        written as ``Adam.step`` would.
    :param features: ``(k * b, n_features)``: the minibatches' features, one after the other.
    :param actions: ``(k * b, 1)`` (int64): the taken actions.
    :param targets: ``(k * b, 1)``: the TD targets.
    :param batch_size: ``b``; ``k`` is the number of rows over it.
    :param max_grad_norm: the gradient-norm clipping threshold.
    :return: ``(k,)``: each update's loss (before its step).
    """
    linears = _mlp_layers(network)
    assert linears is not None
    group = optimizer.param_groups[0]
    beta1, beta2 = group["betas"]
    learning_rate, eps, weight_decay = group["lr"], group["eps"], group["weight_decay"]
    parameters = [parameter for layer in linears for parameter in (layer.weight, layer.bias)]
    sizes = [parameter.numel() for parameter in parameters]
    offsets = np.cumsum([0, *sizes])
    states = [optimizer.state[parameter] for parameter in parameters]
    optimizer.zero_grad(set_to_none=True)  # the updates never write .grad; leave none stale
    n_updates = features.shape[0] // batch_size
    # (n_params,) each: the copies' numpy views (updated in place, then written back); Adam's step count
    flat_tensors = _flat_adam_state(parameters, states)
    flat_parameters, flat_exp_avg, flat_exp_avg_sq = (tensor.numpy() for tensor in flat_tensors[:3])
    step = float(flat_tensors[3])
    dtype = flat_parameters.dtype
    flat_gradient = np.empty_like(flat_parameters)
    scratch = np.empty_like(flat_parameters)

    def views(flat: np.ndarray) -> list[np.ndarray]:
        return [flat[offsets[i] : offsets[i + 1]].reshape(parameters[i].shape) for i in range(len(parameters))]

    parameter_views, gradient_views = views(flat_parameters), views(flat_gradient)
    weights, biases = parameter_views[0::2], parameter_views[1::2]  # (out, in), (out,) per layer
    weight_grads, bias_grads = gradient_views[0::2], gradient_views[1::2]
    all_features = features.detach().numpy().astype(dtype, copy=False)  # (k * b, n_features)
    all_actions = actions.detach().numpy().reshape(-1)  # (k * b,)
    all_targets = targets.detach().numpy().reshape(-1).astype(dtype, copy=False)  # (k * b,)
    errors = np.empty((n_updates, batch_size), dtype=dtype)  # q - target of every row, for the losses
    last = len(weights) - 1
    n_actions = weights[last].shape[0]
    rows_index = np.arange(batch_size)
    # (b,): a bias's gradient as a product, ones @ g, a fraction of np.sum(g, axis=0)'s time on (b, hidden)
    ones = np.ones(batch_size, dtype=dtype)
    new_action = np.ones(batch_size, dtype=bool)  # (b,): where the action-sorted rows start an action's run
    # the output layer by the taken actions' rows where it is wider than the layer below it (a maze
    # level's cells); a few actions (the bottom level's four moves) are cheaper as one product
    by_action = n_actions > weights[last].shape[1]
    for update in range(n_updates):
        rows = slice(update * batch_size, (update + 1) * batch_size)
        # forward to the last hidden layer, keeping every layer's input: (b, n_features), then (b, hidden)
        inputs = [all_features[rows]]
        for layer in range(last):
            output = inputs[-1] @ weights[layer].T
            output += biases[layer]
            np.maximum(output, 0.0, out=output)
            inputs.append(output)
        taken_actions = all_actions[rows]  # (b,)
        if by_action:
            # the loss sees only the taken action's Q-value, so the output layer is computed for that row
            # of its weight alone: (b, hidden) . (b, hidden) instead of (b, hidden) @ (hidden, n_actions),
            # which with a cell per action (361 on the m = 5 maze, 2,209 on m = 19) was most of an update
            taken_weights = weights[last][taken_actions]  # (b, hidden)
            taken = np.einsum("bh,bh->b", inputs[last], taken_weights) + biases[last][taken_actions]  # (b,)
        else:
            taken = (inputs[last] @ weights[last].T + biases[last])[rows_index, taken_actions]  # (b,)
        error = taken - all_targets[rows]  # (b,)
        errors[update] = error
        # d mean(Huber) / d q_taken: clamp(q - target, -1, 1) / b; the other actions' gradients are zero
        taken_gradient = np.clip(error, -1.0, 1.0) / batch_size  # (b,)
        # the output layer's backward: weight (n_actions, hidden) = the rows' g x summed per action, bias
        # (n_actions,) = their g summed, input (b, hidden) = g W[taken]
        bias_grads[last][:] = np.bincount(taken_actions, weights=taken_gradient, minlength=n_actions)
        if by_action:
            weight_grads[last].fill(0.0)
            # the rows sorted by action, then one sum per action present
            order = np.argsort(taken_actions, kind="stable")
            sorted_actions = taken_actions[order]
            np.not_equal(sorted_actions[1:], sorted_actions[:-1], out=new_action[1:])
            starts = np.flatnonzero(new_action)
            products = taken_gradient[order, None] * inputs[last][order]  # (b, hidden)
            weight_grads[last][sorted_actions[starts]] = np.add.reduceat(products, starts, axis=0)
            gradient = taken_gradient[:, None] * taken_weights  # (b, hidden)
        else:
            output_gradient = np.zeros((batch_size, n_actions), dtype=dtype)  # (b, n_actions)
            output_gradient[rows_index, taken_actions] = taken_gradient
            np.matmul(output_gradient.T, inputs[last], out=weight_grads[last])
            gradient = output_gradient @ weights[last]  # (b, hidden)
        gradient *= inputs[last] > 0  # ReLU's backward, on its output
        for layer in range(last - 1, -1, -1):
            # a linear layer's backward: weight (out, in) = g^T x, bias (out,) = sum_b g, input (b, in) = g W
            np.matmul(gradient.T, inputs[layer], out=weight_grads[layer])
            np.matmul(ones, gradient, out=bias_grads[layer])
            if layer > 0:
                gradient = gradient @ weights[layer]
                gradient *= inputs[layer] > 0  # ReLU's backward, on its output
        # clip_grad_norm_: one scaling of every gradient by max_norm / (norm + 1e-6), at most 1
        norm = float(np.sqrt(np.dot(flat_gradient, flat_gradient)))
        flat_gradient *= min(max_grad_norm / (norm + 1e-6), 1.0)
        if weight_decay:
            flat_gradient += weight_decay * flat_parameters
        # Adam's step (torch's single-tensor Adam: lerp of the first moment, bias-corrected denominator)
        step += 1.0
        # in place through the scratch buffer (no (n_params,) temporaries), each operation in its order
        np.subtract(flat_gradient, flat_exp_avg, out=scratch)
        scratch *= 1.0 - beta1
        flat_exp_avg += scratch
        flat_exp_avg_sq *= beta2
        np.multiply(flat_gradient, 1.0 - beta2, out=scratch)
        scratch *= flat_gradient
        flat_exp_avg_sq += scratch
        np.sqrt(flat_exp_avg_sq, out=scratch)
        scratch /= math.sqrt(1.0 - beta2**step)
        scratch += eps
        np.divide(flat_exp_avg, scratch, out=scratch)
        scratch *= learning_rate / (1.0 - beta1**step)
        flat_parameters -= scratch
    # the Huber loss (beta 1) of every update, from its errors: (k,)
    absolute = np.abs(errors)
    losses = np.where(absolute < 1.0, 0.5 * errors * errors, absolute - 0.5).mean(axis=1)
    flat_tensors[3].fill_(step)
    _store_adam_state(parameters, states, *flat_tensors)
    return th.from_numpy(losses.astype(np.float32))


def dqn_train(model: DQN, gradient_steps: int, batch_size: int) -> None:
    """``model.train(gradient_steps, batch_size)`` (SB3's ``DQN.train``) with the phase's shared work done
    once, for a DQN outside the levels (HRL-MG's selector, :class:`~sb3_hrlmg.hierarchy.policies.MaskedDQN`):
    :func:`dqn_training_job`'s job, computed and finished here."""
    job = dqn_training_job(model, gradient_steps, batch_size)
    job.finish(job.compute())


def dqn_training_job(model: DQN, gradient_steps: int, batch_size: int) -> TrainingJob:
    """``model.train(gradient_steps, batch_size)`` (SB3's ``DQN.train``) with the phase's shared work done
    once, as a :class:`~sb3_hrlmg.hierarchy.training_threads.TrainingJob`, for a DQN outside the levels
    (HRL-MG's selector, :class:`~sb3_hrlmg.hierarchy.policies.MaskedDQN`).

    ``DQN.train`` keeps the target network fixed through the call (it is copied in ``_on_step``), so the
    ``gradient_steps`` minibatches are drawn in one call (the same independent uniform draws; now, in
    the calling thread), their TD targets (with the buffer's ``discounts`` where it gives them) and
    features computed once, and the updates run on numpy's path (:func:`numpy_dqn_updates`, the job's
    computation) where it applies: a features extractor without parameters (SB3's ``CombinedExtractor``
    over the selector's dict) and SB3's ReLU MLP under Adam (:func:`supports_numpy_dqn_updates`).
    Otherwise, or where a row's taken action has a masked Q-value (a masked output has no gradient in
    SB3's update, the MLP's output would), ``model.train`` runs now and the job has nothing left to do.
    The selector's network is as small as a maze level's, so through torch its update is per-call
    overhead, as theirs was (this module's docstring).
    """
    policy = model.policy
    q_net, q_net_target = policy.q_net, policy.q_net_target
    frozen_features = not any(parameter.requires_grad for parameter in q_net.features_extractor.parameters())
    buffer = model.replay_buffer
    done = TrainingJob(compute=lambda: None, finish=lambda _: None)
    if buffer is None or not frozen_features or not supports_numpy_dqn_updates(q_net.q_net, policy.optimizer):
        model.train(gradient_steps=gradient_steps, batch_size=batch_size)
        return done
    data = buffer.sample(gradient_steps * batch_size, env=model._vec_normalize_env)
    actions = data.actions.long()  # (k * b, 1)
    if isinstance(q_net, MaskedQNetwork):
        reached = data.observations["reached"]  # type: ignore[index]  # (k * b, n_actions)
        if bool((reached.gather(1, actions) > 0.5).any()):
            model.train(gradient_steps=gradient_steps, batch_size=batch_size)
            return done
    policy.set_training_mode(True)
    model._update_learning_rate(policy.optimizer)

    def compute() -> th.Tensor:
        with th.no_grad():
            discounts = data.discounts if data.discounts is not None else model.gamma
            next_values = q_net_target(data.next_observations).max(dim=1).values.reshape(-1, 1)  # (k * b, 1)
            targets = data.rewards + (1 - data.dones) * discounts * next_values  # (k * b, 1)
            features = q_net.extract_features(data.observations, q_net.features_extractor)  # (k * b, n_features)
        with single_thread_blas():
            return numpy_dqn_updates(
                q_net.q_net, policy.optimizer, features, actions, targets, batch_size, model.max_grad_norm
            )

    return TrainingJob(compute=compute, finish=lambda losses: record_dqn_updates(model, gradient_steps, losses))


def record_dqn_updates(model: OffPolicyAlgorithm, gradient_steps: int, losses: th.Tensor) -> None:
    """Count a phase's ``gradient_steps`` updates of ``model`` and log their mean loss, as ``DQN.train`` does."""
    model._n_updates += gradient_steps
    model.logger.record("train/n_updates", model._n_updates, exclude="tensorboard")
    model.logger.record("train/loss", float(losses.mean()))


def _rows(observations: th.Tensor | dict[str, th.Tensor], rows: slice) -> th.Tensor | dict[str, th.Tensor]:
    """The ``rows`` of a batch of observations (a tensor, or a dict of them as the levels' are)."""
    if isinstance(observations, dict):
        return {key: value[rows] for key, value in observations.items()}
    return observations[rows]


def autograd_dqn_updates(
    q_net: nn.Module,
    optimizer: th.optim.Optimizer,
    clipped_parameters: list[th.Tensor],
    observations: th.Tensor | dict[str, th.Tensor],
    actions: th.Tensor,
    targets: th.Tensor,
    batch_size: int,
    max_grad_norm: float,
) -> th.Tensor:
    """SB3's DQN update of ``q_net`` on the consecutive minibatches of ``batch_size`` rows, through
    autograd and ``optimizer``; their losses.

    ``DQN.train``'s operations in its order, for any network, optimizer and device: the Q-values of
    the minibatch's inputs, the Huber loss of the taken actions' against ``targets``, the gradient of
    ``clipped_parameters`` (SB3 clips the whole policy's) clipped to norm ``max_grad_norm``, one step.
    The inputs are the observations for a Q-network with a learned features extractor (which then
    gets its gradient), or the phase's features, computed once, for its MLP alone.

    :param q_net: the Q-network (``QNetwork``) or its MLP (``QNetwork.q_net``), from ``observations``
        to Q-values ``(b, n_actions)``.
    :param optimizer: its optimizer.
    :param clipped_parameters: the parameters whose gradient norm is clipped.
    :param observations: ``(k * b, ...)`` (or a dict of such): the minibatches' observations or features, one
        after the other.
    :param actions: ``(k * b, 1)`` (int64): the taken actions.
    :param targets: ``(k * b, 1)``: the TD targets.
    :param batch_size: ``b``; ``k`` is the number of rows over it.
    :param max_grad_norm: the gradient-norm clipping threshold.
    :return: ``(k,)``: each update's loss (before its step).
    """
    n_updates = actions.shape[0] // batch_size
    losses = th.empty(n_updates)
    for update in range(n_updates):
        rows = slice(update * batch_size, (update + 1) * batch_size)
        taken = th.gather(q_net(_rows(observations, rows)), dim=1, index=actions[rows])  # (b, 1)
        loss = nn.functional.smooth_l1_loss(taken, targets[rows])
        optimizer.zero_grad()
        loss.backward()
        th.nn.utils.clip_grad_norm_(clipped_parameters, max_grad_norm)
        optimizer.step()
        losses[update] = loss.detach()
    return losses


def td_targets(q_net_target: QNetwork, data: DictReplayBufferSamples, gamma: float) -> th.Tensor:
    """``DQN.train``'s TD targets of the rows of ``data``, ``(k * b, 1)``: reward plus the discounted greedy
    value of the next observation under the target network (clamped where it is a bounded one), none
    after a reached goal (``done``)."""
    with th.no_grad():
        if isinstance(q_net_target, BoundedQNetwork):
            next_values = q_net_target.greedy_values(data.next_observations).reshape(-1, 1)  # (k * b, 1)
        else:
            next_values = q_net_target(data.next_observations).max(dim=1).values.reshape(-1, 1)
        return data.rewards + (1.0 - data.dones) * gamma * next_values  # (k * b, 1)


def supports_numpy_phase_inputs(q_net: QNetwork, q_net_target: QNetwork) -> bool:
    """Whether :func:`numpy_phase_inputs` computes the features and TD targets of ``q_net`` and its target:
    one-hot cell inputs (``CellOneHotExtractor``, which encodes in numpy too) and SB3's ReLU MLP as the
    target network, on the CPU (:func:`supports_numpy_greedy_values`)."""
    return (
        isinstance(q_net.features_extractor, CellOneHotExtractor)
        and isinstance(q_net_target.features_extractor, CellOneHotExtractor)
        and supports_numpy_greedy_values(q_net_target.q_net)
    )


def numpy_phase_inputs(
    q_net: QNetwork, q_net_target: QNetwork, data: DictReplayBufferSamples, gamma: float
) -> tuple[th.Tensor, th.Tensor]:
    """The features ``(k * b, n_features)`` and TD targets ``(k * b, 1)`` of a training phase's rows,
    computed in numpy (the one-hot encoding, the target network's greedy values): the torch path's
    numbers (``q_net.extract_features``, :func:`td_targets`), to float rounding, at less of torch's
    per-call cost on these sizes. The caller checks :func:`supports_numpy_phase_inputs` first."""
    extractor, target_extractor = q_net.features_extractor, q_net_target.features_extractor
    assert isinstance(extractor, CellOneHotExtractor) and isinstance(target_extractor, CellOneHotExtractor)
    observations = {key: value.numpy() for key, value in data.observations.items()}  # type: ignore[union-attr]
    next_observations = {key: value.numpy() for key, value in data.next_observations.items()}  # type: ignore[union-attr]
    features = extractor.numpy_forward(observations)  # (k * b, n_features)
    # the greedy value of each distinct next observation once (a few hundred cells and goals recur
    # across the phase's rows), then spread back to the rows
    rows = len(features)
    keys = target_extractor.keys
    raw = np.concatenate([next_observations[key].reshape(rows, -1) for key in keys], axis=1)  # (k * b, d)
    representatives, inverse = unique_rows(raw)
    distinct = {key: next_observations[key][representatives] for key in keys}
    next_features = target_extractor.numpy_forward(distinct)  # (n_distinct, n_features)
    q_bound = None
    if isinstance(q_net_target, BoundedQNetwork) and q_net_target.clip_output:
        q_bound = q_net_target.q_bound
    next_values = numpy_greedy_values(q_net_target.q_net, next_features, q_bound)[inverse]  # (k * b,)
    rewards, dones = data.rewards.numpy().reshape(-1), data.dones.numpy().reshape(-1)  # (k * b,)
    targets = rewards + (1.0 - dones) * np.float32(gamma) * next_values  # (k * b,)
    return th.from_numpy(features), th.from_numpy(targets.astype(np.float32).reshape(-1, 1))


def phase_inputs(
    q_net: QNetwork, q_net_target: QNetwork, data: DictReplayBufferSamples, gamma: float
) -> tuple[th.Tensor, th.Tensor]:
    """The features ``(k * b, n_features)`` and TD targets ``(k * b, 1)`` of a training phase's rows for a
    Q-network whose features extractor has no parameters: in numpy, on one BLAS thread, where
    :func:`supports_numpy_phase_inputs` says so, else in torch (``q_net.extract_features``,
    :func:`td_targets`)."""
    if supports_numpy_phase_inputs(q_net, q_net_target):
        with single_thread_blas():
            return numpy_phase_inputs(q_net, q_net_target, data, gamma)
    targets = td_targets(q_net_target, data, gamma)
    with th.no_grad():
        features = q_net.extract_features(data.observations, q_net.features_extractor)  # (k * b, n_features)
    return features, targets


def supports_numpy_greedy_values(network: nn.Module) -> bool:
    """Whether :func:`numpy_greedy_values` computes ``network``'s greedy values: SB3's ReLU MLP with
    biases, on the CPU in float32 or float64."""
    if _mlp_layers(network) is None:
        return False
    parameter = next(network.parameters())
    return parameter.device.type == "cpu" and parameter.dtype in (th.float32, th.float64)


def numpy_greedy_values(
    network: nn.Sequential, features: np.ndarray, q_bound: float | None = None, chunk_rows: int = 2048
) -> np.ndarray:
    """``network(features).max(dim=1).values`` of SB3's ReLU MLP in numpy (float32), clamped to
    ``[-q_bound, 0]`` after the max when ``q_bound`` is given (``BoundedQNetwork.greedy_values``).

    A training phase's TD targets need the target network's greedy value of every minibatch row
    (10,240 on the maze); numpy's calls cost less than torch's on these sizes
    (``benchmarks/bench_maze_learner.py --update-ms`` times the phase with it). Rows go through in
    chunks of ``chunk_rows``, so that a wide output layer (a cell per action) stays in the cache.

    :param network: the MLP (``QNetwork.q_net``), on the CPU; :func:`_mlp_layers` must accept it.
    :param features: ``(rows, n_features)``.
    :param q_bound: magnitude of the bound, or ``None`` for none.
    :param chunk_rows: rows per forward pass.
    :return: ``(rows,)`` float32.
    """
    linears = _mlp_layers(network)
    assert linears is not None, "numpy_greedy_values needs SB3's ReLU MLP with biases"
    # (in, out) weights, contiguous for the products; (out,) biases
    layers = [
        (layer.weight.detach().numpy().astype(np.float32).T.copy(), layer.bias.detach().numpy().astype(np.float32))
        for layer in linears
    ]
    features = np.asarray(features, dtype=np.float32)
    values = np.empty(features.shape[0], dtype=np.float32)
    for start in range(0, features.shape[0], chunk_rows):
        hidden = features[start : start + chunk_rows]
        for index, (weight, bias) in enumerate(layers):
            hidden = hidden @ weight
            hidden += bias
            if index < len(layers) - 1:
                np.maximum(hidden, 0.0, out=hidden)
        values[start : start + chunk_rows] = hidden.max(axis=1)
    if q_bound is not None:
        np.clip(values, -q_bound, 0.0, out=values)
    return values


def unique_rows(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``matrix`` ``(n, d)``: ``(representatives, inverse)`` with
    ``matrix[representatives[inverse]]`` equal to ``matrix`` (rows with the same values in every entry
    share a representative).

    A maze level's training phase draws 10,240 next observations from a few hundred cells and goals, so
    their TD targets need one greedy value per distinct row only. The rows are grouped by one random
    projection each (a sort of ``n`` floats, cheaper than ``np.unique(axis=0)``'s sort of rows), and
    the grouping is then checked entry by entry: should two distinct rows share a projection, every
    row is its own representative.
    """
    n_rows = matrix.shape[0]
    if n_rows == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    weights = np.random.default_rng(0).standard_normal(matrix.shape[1])  # (d,): fixed, no global state
    projection = matrix.astype(np.float64) @ weights  # (n,)
    order = np.argsort(projection, kind="stable")
    sorted_projection = projection[order]
    starts = np.r_[True, sorted_projection[1:] != sorted_projection[:-1]]  # (n,): a new group begins
    representatives = order[starts]  # (n_unique,)
    inverse = np.empty(n_rows, dtype=np.intp)
    inverse[order] = np.cumsum(starts) - 1
    if not np.array_equal(matrix[representatives[inverse]], matrix):
        everyone = np.arange(n_rows, dtype=np.intp)
        return everyone, everyone
    return representatives, inverse
