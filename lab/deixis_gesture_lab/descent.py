"""Gradient descent for the two small nets, with the gradients and the optimiser written out by hand.

Why by hand: the nets are tiny (10k and 3k weights), so a mini-batch step through autograd and
`torch.optim.Adam` is almost all per-call overhead: ~550-900 µs a step of 64 rows here, of which the four
parameter tensors' Adam update alone is ~200 µs. Written out, with every parameter a view into one flat
buffer (so Adam is six calls on one vector, not six per tensor), the same step is ~130 µs. The mathematics is
the same: PyBrain's error 1/2 sum (t - y)^2 averaged over the batch, its exact gradient, and torch's Adam
(L2 weight decay added to the gradient, the same bias corrections and epsilon) or plain SGD; tests check the
gradients against autograd and a run of steps against `torch.optim.Adam` / `SGD`.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from deixis_gesture_nets.networks import PointingNet


class Descent:
    """Trains `net` in place: its parameters become views of one flat buffer that the updates write to."""

    def __init__(
        self,
        net: PointingNet,
        method: str,
        lr: float,
        weight_decay: float = 0.0,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        if method not in ("adam", "sgd"):
            raise ValueError(f"method must be 'adam' or 'sgd', got {method!r}")
        self.method, self.lr, self.weight_decay, self.betas, self.eps = method, lr, weight_decay, betas, eps
        linears = [m for m in net.layers if isinstance(m, nn.Linear)]
        if len(linears) not in (1, 2):
            raise ValueError(f"Descent handles one or two linear layers, got {len(linears)}")
        params = [p for layer in linears for p in (layer.weight, layer.bias)]
        self.theta = torch.cat([p.detach().reshape(-1) for p in params])
        self.grad = torch.zeros_like(self.theta)
        self._w: list[torch.Tensor] = []
        self.grads: list[torch.Tensor] = []  # views of `grad`, one per parameter, in `parameters()` order
        offset = 0
        for p in params:
            size = p.numel()
            view = self.theta[offset : offset + size].view(p.shape)
            p.data = view  # the net now reads the flat buffer: no copy back, validation sees every update
            self._w.append(view)
            self.grads.append(self.grad[offset : offset + size].view(p.shape))
            offset += size
        self.hidden = len(linears) == 2
        self._params = params
        self._m = torch.zeros_like(self.theta)
        self._v = torch.zeros_like(self.theta)
        self._denom = torch.empty_like(self.theta)
        self.steps = 0

    def gradient(self, x: torch.Tensor, t: torch.Tensor) -> float:
        """Fill `self.grad` with d(loss)/d(theta) on the batch; returns the batch's summed error 1/2 sum (t-y)^2."""
        n = len(x)
        if self.hidden:
            w1, b1, w2, b2 = self._w
            gw1, gb1, gw2, gb2 = self.grads
            h = torch.addmm(b1, x, w1.T).sigmoid_()
            r = torch.addmm(b2, h, w2.T).sub_(t)
        else:
            w, b = self._w
            gw2, gb2 = self.grads
            h, r = x, torch.addmm(b, x, w.T).sub_(t)
        error = 0.5 * float(torch.dot(r.reshape(-1), r.reshape(-1)))
        r.div_(n)  # d(mean over the batch)/dy
        torch.mm(r.T, h, out=gw2)
        torch.sum(r, 0, out=gb2)
        if self.hidden:
            dz = (r @ w2).mul_(h).mul_(1.0 - h)  # sigmoid'(z) = h (1 - h)
            torch.mm(dz.T, x, out=gw1)
            torch.sum(dz, 0, out=gb1)
        return error

    def step(self, x: torch.Tensor, t: torch.Tensor) -> float:
        """One update on the batch (x, t); returns its summed error before the update."""
        error = self.gradient(x, t)
        g, theta = self.grad, self.theta
        if self.weight_decay:
            g.add_(theta, alpha=self.weight_decay)
        self.steps += 1
        if self.method == "sgd":
            theta.add_(g, alpha=-self.lr)
            return error
        beta1, beta2 = self.betas
        self._m.lerp_(g, 1 - beta1)
        self._v.mul_(beta2).addcmul_(g, g, value=1 - beta2)
        correction1 = 1 - beta1**self.steps
        correction2 = 1 - beta2**self.steps
        torch.sqrt(self._v, out=self._denom).div_(math.sqrt(correction2)).add_(self.eps)
        theta.addcdiv_(self._m, self._denom, value=-self.lr / correction1)
        return error

    def release(self, theta: torch.Tensor | None = None) -> None:
        """Load `theta` (default: the current one) into the net and give each parameter its own storage again,
        so the net saves and loads as any torch module and later updates no longer reach it."""
        if theta is not None:
            self.theta.copy_(theta)
        for p in self._params:
            p.data = p.data.clone()


class TorchDescent:
    """Descent's interface (`theta`, `lr`, `step`, `release`) for any net, through autograd and torch.optim.

    Why beside the hand-written one: the grid edge net (convolutions) is no one- or two-layer net, and it is
    big enough (~0.2 M weights) that autograd's per-call overhead no longer dominates a step. Its parameters
    are views into one flat `theta` too, so the early-stopping loop keeps and restores the best epoch the same
    way. `angle_loss` adds w * (1 - cos(decoded angle - target angle)) on rows with a pointing target, a loss
    on the angle itself beside PyBrain's error on the 8-code (which keeps the strength's meaning)."""

    def __init__(self, net: nn.Module, lr: float, weight_decay: float = 0.0, angle_loss: float = 0.0) -> None:
        from deixis_gesture_nets.tuning import UNIT

        self.net = net
        params = list(net.parameters())
        self.theta = torch.cat([p.detach().reshape(-1) for p in params])
        offset = 0
        for p in params:
            p.data = self.theta[offset : offset + p.numel()].view(p.shape)
            offset += p.numel()
        self._params = params
        self.opt = torch.optim.Adam(params, lr=lr, weight_decay=weight_decay)
        self.angle_loss = angle_loss
        self._unit = torch.as_tensor(UNIT, dtype=torch.float32)

    @property
    def lr(self) -> float:
        return float(self.opt.param_groups[0]["lr"])

    @lr.setter
    def lr(self, value: float) -> None:
        for group in self.opt.param_groups:
            group["lr"] = value

    def loss(self, x: torch.Tensor, t: torch.Tensor) -> tuple[torch.Tensor, float]:
        """(the batch's mean loss to descend, its summed PyBrain error 1/2 sum (t - y)^2)."""
        y = self.net(x)
        err = 0.5 * ((y - t) ** 2).sum(dim=1)
        loss = err.mean()
        if self.angle_loss:
            v, u = y @ self._unit, t @ self._unit
            on = u.norm(dim=1) > 1e-6
            if bool(on.any()):
                cos = (v[on] * u[on]).sum(dim=1) / (v[on].norm(dim=1) * u[on].norm(dim=1) + 1e-6)
                loss = loss + self.angle_loss * (1.0 - cos).sum() / len(x)
        return loss, float(err.detach().sum())

    def step(self, x: torch.Tensor, t: torch.Tensor) -> float:
        """One Adam update on the batch; returns its summed PyBrain error before the update."""
        self.opt.zero_grad(set_to_none=False)
        loss, error = self.loss(x, t)
        loss.backward()
        self.opt.step()
        return error

    def release(self, theta: torch.Tensor | None = None) -> None:
        if theta is not None:
            self.theta.copy_(theta)
        for p in self._params:
            p.data = p.data.clone()
            p.grad = None
