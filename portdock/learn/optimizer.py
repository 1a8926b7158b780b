"""The optimizers of the stacked Q-networks: Adam, or plain SGD, with a learning rate per member.

:class:`StackedAdam` steps ``M`` independent networks (:class:`portdock.learn.networks.StackedQNetwork`)
as one: member ``m`` only ever sees its own gradients, its own moments and its own
learning rate, which Population Based Training changes (or copies from another member)
by writing one entry; :meth:`StackedAdam.clip_grad_norm_` clips each member's gradient on
its own. :func:`flush_denormals` keeps the decaying moments from slowing the CPU down.

:class:`StackedSGD` is plain gradient descent on the same stacked memory, the optimizer of
the table network (``DQNConfig(network="table")``): on a table a sampled pair's value
moves by ``lr`` times its gradient and nothing else moves, which is eq. (1)'s update, while
Adam's moments keep moving rows that were not sampled, and its sign-like steps of size
``lr`` ignore how far a value is from its target. :func:`make_optimizer` picks one by name.

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

import contextlib
import warnings

import numpy as np
import torch

# StackedAdam makes each parameter a view of the columns of one (M, P) tensor, strided along
# the member axis; torch warns once that such a gradient misses its layout contract (made
# for distributed buckets), which costs nothing here
warnings.filterwarnings("ignore", message="grad and param do not obey the gradient layout contract")

__all__ = ["StackedAdam", "StackedSGD", "OPTIMIZERS", "make_optimizer", "flush_denormals"]


@contextlib.contextmanager
def flush_denormals():
    """Inside the block, float32 numbers below ``1.2e-38`` count as zero (``torch.set_flush_denormal``).

    Adam's first moment shrinks by ``beta1 = 0.9`` at every step where a gradient is 0 (a
    dead ReLU unit), and after some 800 such steps it is *denormal*, a number x86 CPUs
    compute with 10 to 100 times slower: a tenth of the moments were, and made the whole
    Adam step three times slower. Flushing them to 0 changes a parameter by less than
    ``1e-30``. Torch cannot report the setting, so on leaving the block it is off again.
    """
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(False)


class _StackedOptimizer:
    """The stacked memory both optimizers share: parameters and gradients as ``(M, P)`` rows.

    See :class:`StackedAdam` for the layout; subclasses add the update (:meth:`step`) and
    the state a checkpoint holds.
    """

    def __init__(self, params, lr):
        self.params = list(params)
        members = self.params[0].shape[0]
        self.lr = torch.as_tensor(lr, dtype=torch.float32).expand(members).clone()
        self.step_count = torch.zeros(members)
        with torch.no_grad():
            self.flat = torch.cat([p.detach().reshape(members, -1) for p in self.params], dim=1)
        self.flat_grad = torch.zeros_like(self.flat)
        self._grads = self._views(self.flat_grad)
        for p, data, grad in zip(self.params, self._views(self.flat), self._grads):
            p.data = data
            p.grad = grad

    def _views(self, flat: torch.Tensor) -> list[torch.Tensor]:
        """Views of the columns of ``flat`` shaped like each parameter."""
        views, start = [], 0
        for p in self.params:
            size = p[0].numel()
            views.append(flat[:, start:start + size].view(p.shape))
            start += size
        return views

    def _adopt_grads(self) -> None:
        """Copy any gradient assigned from outside (``p.grad = ...``) into :attr:`flat_grad`.

        A missing gradient (``None``) counts as zero.
        """
        for p, g in zip(self.params, self._grads):
            if p.grad is not g:
                g.copy_(p.grad) if p.grad is not None else g.zero_()
                p.grad = g

    def zero_grad(self) -> None:
        """Zero every gradient (in place: they stay views of :attr:`flat_grad`)."""
        self.flat_grad.zero_()
        for p, g in zip(self.params, self._grads):
            if p.grad is not g:
                p.grad = g

    def numpy_grads(self) -> list[np.ndarray]:
        """Numpy views of every parameter's gradient, in parameter order (columns of :attr:`flat_grad`).

        A hand-written backward pass (:meth:`NumpyQNetwork.backward`) writes into these.
        """
        return [g.numpy() for g in self._grads]

    def clip_grad_norm_(self, max_norm: float) -> torch.Tensor:
        """Scale each member's gradient to a global L2 norm of at most ``max_norm``; returns the norms ``(M,)``."""
        self._adopt_grads()
        g = self.flat_grad.numpy()  # the same memory, in numpy (see StackedAdam's docstring)
        norms = np.sqrt(np.einsum("mp,mp->m", g, g))  # each member's global L2 norm
        g *= np.minimum(max_norm / (norms + 1e-6), 1.0)[:, None]
        return torch.from_numpy(norms)


class StackedSGD(_StackedOptimizer):
    """Plain stochastic gradient descent over stacked parameters, one learning rate per member.

    ``p[m] -= lr[m] * grad[m]``: no momentum, no moments, so a parameter whose gradient is
    0 does not move. On the table network (one value per state and action) a minibatch
    mean loss gives a sampled pair the gradient ``w_j δ_j / B``, so ``lr = α B`` moves a
    pair drawn once the share ``α`` of the way to its target, as eq. (1) does (chapter 3).
    A pair drawn ``k`` times in one minibatch gets the sum of its ``k`` gradients and would
    move ``k α`` of the way (past its target where ``k α > 1``);
    :meth:`portdock.learn.dqn.DQN.update` divides each by ``k``
    (:func:`portdock.learn.dqn.duplicates`), so it moves ``α`` of the way to the mean of its
    ``k`` targets. The per-member gradient
    clipping (:meth:`clip_grad_norm_`) can shorten a step. The memory layout and the
    clipping are :class:`StackedAdam`'s; a checkpoint holds the rates and step counts only.
    """

    def step(self) -> None:
        """One gradient-descent update of every member (a product and a subtraction over all rows)."""
        self._adopt_grads()
        self.step_count += 1
        self.flat.sub_(self.lr[:, None] * self.flat_grad)

    def state_dict(self) -> dict:
        """Tensors that restore the optimizer exactly."""
        return {"lr": self.lr.clone(), "step_count": self.step_count.clone()}

    def load_state_dict(self, state: dict) -> None:
        """Restore what :meth:`state_dict` saved."""
        self.lr.copy_(state["lr"])
        self.step_count.copy_(state["step_count"])

    def copy_member(self, src: int, dst: int) -> None:
        """Copy member ``src``'s step count and learning rate onto member ``dst``."""
        self.step_count[dst] = self.step_count[src]
        self.lr[dst] = self.lr[src]


class StackedAdam(_StackedOptimizer):
    """Adam (Kingma & Ba) over stacked parameters with one learning rate per member.

    ``lr`` is a float tensor ``(M,)``; ``lr[m]`` scales member ``m``'s update and nothing
    else, so Population Based Training can change one member's rate (or copy another's
    state) by writing a slice. Everything else is elementwise, as in ``torch.optim.Adam``.

    The optimizer keeps all parameters in one ``(M, P)`` tensor, :attr:`flat` (row ``m``
    is member ``m``'s ``P`` numbers), and their gradients in another, :attr:`flat_grad`:
    on construction every parameter, and its ``.grad``, becomes a view of its columns, so
    the network computes with them as before and backward accumulates into
    :attr:`flat_grad` in place. Then an update, a ``zero_grad`` and the per-member
    gradient clipping (:meth:`clip_grad_norm_`) are a handful of array operations,
    however many layers there are. ``exp_avg`` and ``exp_avg_sq`` are lists of views
    shaped like the parameters.

    :meth:`step` runs torch's fused Adam kernel on each member's row;
    :meth:`clip_grad_norm_` computes in numpy on a view of the same memory
    (``Tensor.numpy()`` copies nothing), since on arrays of a few thousand numbers an
    elementwise torch call costs 3 to 10 microseconds and the numpy call a third of that.
    A test checks the step against ``torch.optim.Adam``.
    """

    def __init__(self, params, lr, betas=(0.9, 0.999), eps: float = 1e-8):
        super().__init__(params, lr)
        members = self.flat.shape[0]
        self.betas, self.eps = betas, eps
        self._exp_avg, self._exp_avg_sq = torch.zeros_like(self.flat), torch.zeros_like(self.flat)
        self.exp_avg, self.exp_avg_sq = self._views(self._exp_avg), self._views(self._exp_avg_sq)
        # each member's row of the parameters, gradients, moments and step count, for step()
        self._rows = [list(t.unbind(0)) for t in (self.flat, self.flat_grad, self._exp_avg, self._exp_avg_sq)]
        self._rows.append([self.step_count[m:m + 1] for m in range(members)])

    def step(self) -> None:
        """One Adam update of every member.

        Runs torch's fused Adam kernel (the one ``torch.optim.Adam(fused=True)`` calls):
        one pass over each member's row of :attr:`flat`, its gradient and moments, instead
        of a dozen elementwise passes. Members that share a learning rate share a call.
        """
        self._adopt_grads()
        self.step_count += 1  # the kernel reads the step counts; torch.optim increments them first
        by_rate: dict[float, list[int]] = {}
        for m, lr in enumerate(self.lr.tolist()):
            by_rate.setdefault(lr, []).append(m)
        b1, b2 = self.betas
        rows = self._rows
        for lr, members in by_rate.items():
            torch._fused_adam_([rows[0][m] for m in members], [rows[1][m] for m in members],
                               [rows[2][m] for m in members], [rows[3][m] for m in members], [],
                               [rows[4][m] for m in members], lr=lr, beta1=b1, beta2=b2, weight_decay=0.0,
                               eps=self.eps, amsgrad=False, maximize=False)

    def state_dict(self) -> dict:
        """Tensors that restore the optimizer exactly."""
        return {"lr": self.lr.clone(), "step_count": self.step_count.clone(),
                "exp_avg": [t.clone() for t in self.exp_avg], "exp_avg_sq": [t.clone() for t in self.exp_avg_sq]}

    def load_state_dict(self, state: dict) -> None:
        """Restore what :meth:`state_dict` saved."""
        self.lr.copy_(state["lr"])
        self.step_count.copy_(state["step_count"])
        for dst, src in zip(self.exp_avg + self.exp_avg_sq, state["exp_avg"] + state["exp_avg_sq"]):
            dst.copy_(src)

    def copy_member(self, src: int, dst: int) -> None:
        """Copy member ``src``'s moments, step count and learning rate onto member ``dst``."""
        for t in (self._exp_avg, self._exp_avg_sq):
            t[dst] = t[src]
        self.step_count[dst] = self.step_count[src]
        self.lr[dst] = self.lr[src]


#: The optimizers :class:`portdock.learn.config.DQNConfig` knows (its ``optimizer`` field).
OPTIMIZERS = {"adam": StackedAdam, "sgd": StackedSGD}


def make_optimizer(name: str, params, lr):
    """The stacked optimizer called ``name`` (:data:`OPTIMIZERS`) over ``params``, rates ``lr``."""
    if name not in OPTIMIZERS:
        raise ValueError(f"unknown optimizer {name!r}; choose {' or '.join(OPTIMIZERS)}")
    return OPTIMIZERS[name](params, lr)
