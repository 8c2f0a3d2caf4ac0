"""Shapley values of a policy: exact enumeration, Kernel SHAP and Deep SHAP.

All three explain a :class:`~asvdock.explain.policy.PolicyFunction` ``f`` at
test observations ``x`` relative to a (weighted) background set ``B``, with the
interventional value function of the thesis (eq. 3.38, section 2.4.1.2; a
"missing" state takes its value from a background row)::

    v_x(S) = sum_b w_b f(x_S, b_{not S})      (w_b: background weights)
    phi_j  = sum_{S not containing j} |S|! (d - |S| - 1)! / d! * (v_x(S + j) - v_x(S))

so ``f(x) = E_w[f(B)] + sum_j phi_j`` (local accuracy, eq. 3.38).

* ``exact`` evaluates ``v_x`` on all ``2^d`` coalitions (vectorised over test
  states x coalitions x background rows, in chunks) and combines them with
  the Shapley weights: no estimation error. A state that is constant over the
  background and equal to it in ``x`` (``l`` in the valid sets: starts in
  contact are redrawn) is a null player: its value is exactly 0 and it is left
  out of the enumeration, which halves the work per such state.
* ``kernel`` is shap's ``KernelExplainer`` (``l1_reg=False``, as the thesis).
  With ``nsamples >= 2^d - 2`` it enumerates every coalition and is exact too.
* ``deep`` is shap's ``DeepExplainer`` (DeepLIFT rescale rule against every
  background row) on the torch module; fast, but only an approximation.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import torch

from asvdock.explain.policy import PolicyFunction, Saturation, deep_compatible

METHODS = ("exact", "kernel", "deep")
MAX_EXACT_FEATURES = 14
DEFAULT_MAX_ROWS = 1 << 14
"""Policy evaluations per batch of the exact method (memory: rows x widest layer x 4 bytes)."""


@dataclass
class Background:
    """Background observations ``data`` ``(B, d)`` with weights ``(B,)`` summing to 1.

    ``counts`` (when the rows are k-means centres) is the number of original
    states each centre stands for; ``weights = counts / counts.sum()``.
    """

    data: np.ndarray
    weights: np.ndarray
    counts: np.ndarray | None = None

    @classmethod
    def uniform(cls, data: np.ndarray) -> Background:
        data = np.asarray(data, dtype=float)
        return cls(data, np.full(len(data), 1.0 / len(data)))

    def __len__(self) -> int:
        return len(self.data)

    @property
    def is_uniform(self) -> bool:
        return bool(np.allclose(self.weights, self.weights[0]))

    def unweighted(self) -> np.ndarray:
        """Rows with equal weights giving the same average: centres repeated by their counts."""
        if self.is_uniform:
            return self.data
        if self.counts is None:
            raise ValueError("a weighted background without counts cannot be expanded to equal weights")
        return np.repeat(self.data, self.counts.astype(int), axis=0)


@dataclass
class Explanation:
    """SHAP values of ``n`` test observations: ``values[i, j, a]`` = contribution of state j to output a.

    ``base_values`` ``(n, k)`` is the expected output over the background
    (phi_0 of eq. 3.38) and ``outputs`` ``(n, k)`` the policy's output at
    ``data``; for the exact method ``base + sum_j phi_j = outputs`` to rounding.
    """

    values: np.ndarray
    base_values: np.ndarray
    outputs: np.ndarray
    data: np.ndarray
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    output_units: tuple[str, ...]
    method: str
    seconds: float
    info: dict = field(default_factory=dict)

    @property
    def reconstruction(self) -> np.ndarray:
        """``base + sum_j phi_j`` ``(n, k)``: the explanation model's output (eq. 3.38)."""
        return self.base_values + self.values.sum(axis=1)


# ----------------------------------------------------------------------------- exact
def coalition_masks(d: int) -> np.ndarray:
    """All ``2^d`` coalitions as a boolean ``(2^d, d)`` array; row ``s`` has bit ``j`` of ``s`` in column j."""
    return ((np.arange(1 << d)[:, None] >> np.arange(d)) & 1).astype(bool)


def shapley_weights(d: int) -> np.ndarray:
    """``w(s) = s! (d - s - 1)! / d!`` for ``s = 0 .. d-1``: the weight of adding a state to a coalition of size s."""
    return np.array([math.factorial(s) * math.factorial(d - s - 1) / math.factorial(d) for s in range(d)])


def combine(v: np.ndarray) -> np.ndarray:
    """Shapley values ``(n, a, k)`` from coalition values ``v (n, 2^a, k)`` in :func:`coalition_masks` order.

    ``phi_j = sum_{S without j} w(|S|) (v(S + j) - v(S))``, formed from the
    differences themselves, so a state that never changes the output gets exactly 0.
    """
    n, C, k = v.shape
    a = C.bit_length() - 1
    sizes = coalition_masks(a).sum(axis=1)
    weight = shapley_weights(a)
    phi = np.empty((n, a, k))
    for j in range(a):
        pairs = v.reshape(n, C >> (j + 1), 2, 1 << j, k)
        without = np.arange(C).reshape(C >> (j + 1), 2, 1 << j)[:, 0]
        phi[:, j] = np.einsum("nabk,ab->nk", pairs[:, :, 1] - pairs[:, :, 0], weight[sizes[without]])
    return phi


def _null_players(x: np.ndarray, background: np.ndarray) -> np.ndarray:
    """``(n, d)`` True where state j of test row i cannot change any input: constant background equal to x_j."""
    constant = np.all(background == background[:1], axis=0)
    return constant[None, :] & (x == background[:1])


def _coalition_values_torch(
    module: torch.nn.Module,
    x: np.ndarray,
    background: Background,
    active: np.ndarray,
    max_rows: int,
) -> np.ndarray:
    """``v (n, 2^a, k)`` float64: weighted background mean of the module on every masked input.

    If the module starts with a ``Linear`` layer (every policy here does), its
    pre-activations are additive over the states:
    ``z(S, b) = W b + c + sum_{j in S} W_j (x_j - b_j)``. The active states are
    split in a low and a high half, the two partial sums are tabulated for
    every half-coalition and added by broadcasting, so the first layer costs
    one addition per unit instead of ``d`` multiply-adds. Inputs are in the
    module's dtype (float32 for agents; float64 modules give float64 values).
    """
    first, rest = _split_first_linear(module)
    forward = _in_place_forward(rest)
    dtype = next(module.parameters()).dtype
    bg = torch.as_tensor(background.data, dtype=dtype)
    weights = torch.as_tensor(background.weights, dtype=torch.float64)
    xt = torch.as_tensor(x, dtype=dtype)
    n, B, a = len(x), len(bg), len(active)
    low, high = active[: (a + 1) // 2], active[(a + 1) // 2 :]
    masks_low = torch.as_tensor(coalition_masks(len(low)), dtype=dtype)
    masks_high = torch.as_tensor(coalition_masks(len(high)), dtype=dtype)
    n_low, n_high = len(masks_low), len(masks_high)
    per_test = n_low * n_high * B
    tests_per_batch = max(1, max_rows // per_test)
    highs_per_batch = max(1, min(n_high, max_rows // (n_low * B)))
    values = []
    with torch.inference_mode():
        if first is None:
            first = torch.nn.Identity()
            weight = torch.eye(x.shape[1], dtype=dtype)
            bias = torch.zeros(x.shape[1], dtype=dtype)
        else:
            weight, bias = first.weight, first.bias if first.bias is not None else 0.0
        base = bg @ weight.T + bias  # (B, h)
        for t0 in range(0, n, tests_per_batch):
            delta = xt[t0 : t0 + tests_per_batch, None, :] - bg[None]  # (T, B, d)
            part_low = torch.einsum("sj,tbj,hj->tsbh", masks_low, delta[..., low], weight[:, low])
            part_high = torch.einsum("sj,tbj,hj->tsbh", masks_high, delta[..., high], weight[:, high])
            chunks = []
            for h0 in range(0, n_high, highs_per_batch):
                z = torch.add(part_low[:, None], part_high[:, h0 : h0 + highs_per_batch, None, :, :])
                z.add_(base)
                out = forward(z.reshape(-1, z.shape[-1])).reshape(*z.shape[:4], -1)  # (T, H, L, B, k)
                chunks.append(torch.einsum("thlbk,b->thlk", out.double(), weights))
            values.append(torch.cat(chunks, dim=1).reshape(len(delta), n_low * n_high, -1))
    return torch.cat(values).numpy()


IN_PLACE_ACTIVATIONS = {torch.nn.Tanh: torch.Tensor.tanh_, torch.nn.ReLU: torch.Tensor.relu_}


def _in_place_forward(module: torch.nn.Module):
    """``module``'s forward; for a Sequential of Linear / Tanh / ReLU / Saturation one that fuses the
    bias into the matrix product and works in place (same values, less memory traffic)."""
    layers = list(module) if isinstance(module, torch.nn.Sequential) else [module]
    known = (torch.nn.Linear, Saturation)
    if not all(isinstance(layer, known) or type(layer) in IN_PLACE_ACTIVATIONS for layer in layers):
        return module

    def forward(z: torch.Tensor) -> torch.Tensor:
        for layer in layers:
            if isinstance(layer, torch.nn.Linear):
                z = z @ layer.weight.T if layer.bias is None else torch.addmm(layer.bias, z, layer.weight.T)
            elif isinstance(layer, Saturation):
                z = z.clamp_(-1.0, 1.0).mul_(layer.scale.to(z.dtype)).add_(layer.offset.to(z.dtype))
            else:
                IN_PLACE_ACTIVATIONS[type(layer)](z)
        return z

    return forward


def _split_first_linear(module: torch.nn.Module) -> tuple[torch.nn.Linear | None, torch.nn.Module]:
    """``(first Linear, remaining layers)`` of a Sequential starting with a Linear, else ``(None, module)``."""
    if isinstance(module, torch.nn.Sequential) and len(module) and isinstance(module[0], torch.nn.Linear):
        return module[0], module[1:]
    return None, module


def _coalition_values_numpy(
    function, x: np.ndarray, background: Background, active: np.ndarray, max_rows: int
) -> np.ndarray:
    """As :func:`_coalition_values_torch` for a plain numpy policy (inputs built with ``np.where``)."""
    bg, weights = background.data, background.weights
    masks = np.zeros((1 << len(active), x.shape[1]), dtype=bool)
    masks[:, active] = coalition_masks(len(active))
    n, (C, d), B = len(x), masks.shape, len(bg)
    coalitions_per_batch = max(1, min(C, max_rows // B))
    values = np.empty((n, C, 0))
    rows = []
    for i in range(n):
        parts = []
        for c0 in range(0, C, coalitions_per_batch):
            m = masks[c0 : c0 + coalitions_per_batch]
            inputs = np.where(m[:, None, :], x[i][None, None, :], bg[None, :, :]).reshape(-1, d)
            out = function(inputs).reshape(len(m), B, -1)
            parts.append(np.einsum("cbk,b->ck", out, weights))
        rows.append(np.concatenate(parts))
    values = np.stack(rows) if rows else values
    return values


def exact_shap(
    policy: PolicyFunction,
    x: np.ndarray,
    background: Background | np.ndarray,
    max_features: int = MAX_EXACT_FEATURES,
    max_rows: int = DEFAULT_MAX_ROWS,
    use_module: bool = True,
) -> Explanation:
    """Exact interventional Shapley values by enumerating every coalition (see the module docstring).

    Cost: ``n x 2^d' x B`` policy evaluations, ``d'`` the states that are not
    null players. The policy's torch module is used when it has one
    (``use_module=False`` forces its numpy function). The module sees the
    policy's per-state ``preprocess`` (normalisation) of the inputs: an
    elementwise map of each state commutes with the masking, so the values are the same.
    """
    started = time.perf_counter()
    background = background if isinstance(background, Background) else Background.uniform(background)
    x = _checked_inputs(x, policy)
    d, k = policy.input_dim, policy.output_dim
    inputs, reference = x, background
    if use_module and policy.module is not None:
        inputs = policy.preprocess(x)
        reference = Background(policy.preprocess(background.data), background.weights, background.counts)
    null = _null_players(inputs, reference.data)
    values = np.zeros((len(x), d, k))
    base = np.zeros((len(x), k))
    outputs = np.zeros((len(x), k))
    evaluations = 0
    patterns, group = np.unique(null, axis=0, return_inverse=True)
    for p, pattern in enumerate(patterns):
        active = np.flatnonzero(~pattern)
        if len(active) > max_features:
            raise ValueError(
                f"exact SHAP enumerates 2^{len(active)} coalitions; more than max_features={max_features} "
                "states vary: use method 'kernel' or raise max_features"
            )
        rows = np.flatnonzero(group.ravel() == p)
        if use_module and policy.module is not None:
            v = _coalition_values_torch(policy.module, inputs[rows], reference, active, max_rows)
        else:
            v = _coalition_values_numpy(policy.function, x[rows], background, active, max_rows)
        values[rows[:, None], active[None, :], :] = combine(v)
        base[rows], outputs[rows] = v[:, 0], v[:, -1]
        evaluations += len(rows) * (1 << len(active)) * len(background)
    return Explanation(
        values,
        base,
        outputs,
        x,
        policy.input_names,
        policy.output_names,
        policy.output_units,
        "exact",
        time.perf_counter() - started,
        {"policy_evaluations": int(evaluations), "background_rows": len(background)},
    )


# ---------------------------------------------------------------------------- kernel
def kernel_shap(
    policy: PolicyFunction,
    x: np.ndarray,
    background: Background | np.ndarray,
    nsamples: int | str = "auto",
    seed: int = 0,
) -> Explanation:
    """shap's ``KernelExplainer`` with ``l1_reg=False`` (thesis 3.5.1); ``nsamples`` as shap's (auto = 2d + 2048)."""
    import shap

    started = time.perf_counter()
    background = background if isinstance(background, Background) else Background.uniform(background)
    x = _checked_inputs(x, policy)
    data = shap.utils._legacy.DenseData(background.data, list(policy.input_names), None, background.weights)
    np.random.seed(seed)  # KernelExplainer samples coalitions with numpy's global generator
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        explainer = shap.KernelExplainer(policy, data, keep_index=False)
        raw = explainer.shap_values(x, nsamples=nsamples, l1_reg=False, silent=True)
    settings = {"nsamples": nsamples, "background_rows": len(background)}
    return _shap_explanation(policy, x, raw, explainer.expected_value, "kernel", started, settings)


# ------------------------------------------------------------------------------ deep
def deep_shap(policy: PolicyFunction, x: np.ndarray, background: Background | np.ndarray) -> Explanation:
    """shap's ``DeepExplainer`` on the policy's torch module (k-means centres repeated by their counts)."""
    import shap

    if policy.module is None:
        raise ValueError("method 'deep' needs a torch policy (an agent or a torch module), not a plain function")
    started = time.perf_counter()
    background = background if isinstance(background, Background) else Background.uniform(background)
    x = _checked_inputs(x, policy)
    module = deep_compatible(policy.module)
    dtype = next(module.parameters()).dtype
    reference = torch.as_tensor(policy.preprocess(background.unweighted()), dtype=dtype)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        explainer = shap.DeepExplainer(module, reference)
        raw = explainer.shap_values(torch.as_tensor(policy.preprocess(x), dtype=dtype), check_additivity=False)
    settings = {"background_rows": len(reference)}
    return _shap_explanation(policy, x, raw, explainer.expected_value, "deep", started, settings)


def _shap_explanation(
    policy: PolicyFunction, x: np.ndarray, raw, expected_value, method: str, started: float, settings: dict
) -> Explanation:
    """An :class:`Explanation` from a shap explainer's values and expected value."""
    values = _as_nd(raw, len(x), policy.input_dim, policy.output_dim)
    base = np.broadcast_to(np.asarray(expected_value, float).reshape(1, -1), (len(x), policy.output_dim))
    return Explanation(
        values,
        base.copy(),
        policy(x),
        x,
        policy.input_names,
        policy.output_names,
        policy.output_units,
        method,
        time.perf_counter() - started,
        settings,
    )


def explain(policy: PolicyFunction, x: np.ndarray, background: Background | np.ndarray, method: str = "exact", **kw):
    """Dispatch to :func:`exact_shap`, :func:`kernel_shap` or :func:`deep_shap`."""
    functions = {"exact": exact_shap, "kernel": kernel_shap, "deep": deep_shap}
    if method not in functions:
        raise ValueError(f"method must be one of {METHODS}, got '{method}'")
    return functions[method](policy, x, background, **kw)


def _checked_inputs(x: np.ndarray, policy: PolicyFunction) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[None]
    if x.ndim != 2 or x.shape[1] != policy.input_dim:
        raise ValueError(f"observations must have shape (n, {policy.input_dim}), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("observations contain NaN or infinity")
    return x


def _as_nd(raw, n: int, d: int, k: int) -> np.ndarray:
    """shap's output (list of k arrays ``(n, d)`` or one array ``(n, d, k)`` / ``(n, d)``) as ``(n, d, k)``."""
    if isinstance(raw, list):
        return np.stack([np.asarray(r, float) for r in raw], axis=-1).reshape(n, d, k)
    return np.asarray(raw, float).reshape(n, d, k)
