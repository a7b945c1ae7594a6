"""The "torch" back end: the step on torch tensors on a device (cpu, cuda), the same model, noise and detector.

Why a back end and not a second simulator: the model builds to the same coefficient arrays (builder/), the noise
is drawn by the same per-trial numpy generators in the same blocks (noise/) and copied to the device once per
block, and the saccade detector is the simulator's host code. So trial k on a device sees exactly the noise of
trial k on numpy, and the back ends differ only in the rounding of their FFTs and exponentials (a test holds
them to 1e-9 in float64). Only the per-step arithmetic moves: outputs, pooled sums, every kernel coupling by
one batched rfft / product / irfft, the Euler update, the whole batch at once (no chunks). The device makes the
batch fast (a GPU integrates thousands of trials per step); the host still draws the noise and reads one column
(the saccade node) per step to run the detector, which is the price of identical results.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .base import Backend

if TYPE_CHECKING:
    import torch

    from ..simulator import Simulator


def torch_device(name: str, threads: int | None = None) -> torch.device:
    """A torch.device for `name` ('cpu', 'cuda', 'cuda:1'), or ValueError saying why it cannot be used.

    `threads` sets torch's intra-op CPU threads (process-wide). One is best here: a step's tensors are small,
    and with torch's default two threads on a loaded 2-core machine a step took ~20x longer (thread wake-ups).
    """
    try:
        import torch
    except ImportError as exc:  # pragma: no cover - torch is a dependency of the project
        raise ValueError(f"device {name!r} needs torch, which is not installed") from exc
    try:
        dev = torch.device(name)
    except RuntimeError as exc:
        raise ValueError(f"device {name!r}: not a torch device name (cpu, cuda, cuda:N)") from exc
    if dev.type == "cuda":
        if not torch.cuda.is_available():
            raise ValueError(f"device {name!r}: torch {torch.__version__} sees no CUDA device here "
                             "(use numpy or cpu)")
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise ValueError(f"device {name!r}: only {torch.cuda.device_count()} CUDA device(s)")
    elif dev.type != "cpu":
        raise ValueError(f"device {name!r}: only cpu and cuda are supported")
    if threads is not None:
        if threads < 1:
            raise ValueError(f"torch threads must be >= 1, got {threads}")
        torch.set_num_threads(threads)
    return dev


class TorchBackend(Backend):
    """The state `u` and the integrator Σ t(s) as tensors on the device; the rest is the simulator's."""

    name = "torch"
    memory_traces = False  # its step mirrors the fields and nodes only: a model with traces is refused

    def __init__(self, sim: Simulator, device: str | None = None) -> None:
        import torch

        super().__init__(sim, device)
        self.torch = torch
        self.device = torch_device(device or "cpu")
        self.t_block: torch.Tensor | None = None  # the current noise block on the device (None until drawn)

    @classmethod
    def check(cls) -> None:
        try:
            import torch  # noqa: F401
        except ImportError as exc:  # pragma: no cover - torch is a dependency of the project
            raise ValueError(f"the torch back end needs torch: {exc}") from exc

    # ------------------------------------------------------------ tensors
    def _t(self, a: np.ndarray) -> torch.Tensor:
        return self.torch.as_tensor(np.ascontiguousarray(a), device=self.device)

    def get_u(self) -> np.ndarray:
        return self._tu.cpu().numpy().copy()

    def set_u(self, u: np.ndarray) -> None:
        self._tu = self._t(u)

    def get_row(self, row: int) -> np.ndarray:
        return self._tu[row].cpu().numpy()

    def get_fs_sum(self) -> np.ndarray:
        return self.t_fs_sum.cpu().numpy().copy()

    def set_fs_sum(self, fs_sum: np.ndarray) -> None:
        self.t_fs_sum = self._t(fs_sum)

    def select(self, keep: np.ndarray) -> None:
        idx = self._t(keep)
        self._tu, self.t_fs_sum = self._tu[idx], self.t_fs_sum[idx]

    def release(self, slices: list[slice]) -> None:
        h = self._t(self.sim.model.h)
        for sl in slices:
            self._tu[:, sl] = h[sl]

    def load(self) -> None:
        m, t = self.sim.model, self._t
        kc = m.kernel_couplings
        self.t_half_beta, self.t_decay = t(m.half_beta), t(m.decay)
        pool = np.zeros((m.D, len(m.pool_starts)), m.dtype)  # reduceat as a product with 0/1 columns
        bounds = [*m.pool_starts, m.D]
        for k in range(len(m.pool_starts)):
            pool[bounds[k]:bounds[k + 1], k] = 1.0
        self.t_pool = t(pool)
        self.t_dense = t(kc.dense)  # (sources, targets, F), × Δt/τ of the target as on numpy
        self.t_masks = [(sl, t(mask)) for sl, mask in kc.masked]
        self.noise_changed()

    def inputs_changed(self) -> None:
        self.t_W = self._t(self.sim.W)  # [pooled | 1 | gate] · W, the rows of h + stimuli included

    def noise_changed(self) -> None:
        noise = getattr(self.sim, "noise", None)
        self.t_block = None if noise is None else self._t(noise.block)

    # ------------------------------------------------------------ dynamics
    def _couplings(self, f: Any, inp: Any) -> None:
        """inp[:, target] += Σ K ∗ (mask · f[:, source]), as KernelCouplings.add_to does on numpy (f is t)."""
        kc, torch = self.sim.model.kernel_couplings, self.torch
        if not kc.targets:
            return
        B, n = f.shape[0], self.sim.model.n
        parts = []
        if kc.n_plain:
            if kc.plain_block is not None:
                parts.append(f[:, kc.plain_block].reshape(B, kc.n_plain, n))
            else:
                parts.append(torch.stack([f[:, sl] for sl in kc.plain], 1))
        parts += [(f[:, sl] * mask)[:, None] for sl, mask in self.t_masks]
        x = parts[0] if len(parts) == 1 else torch.cat(parts, 1)
        spec = torch.fft.rfft(x, n=kc.length)
        acc = torch.einsum("bgf,gtf->btf", spec, self.t_dense)
        y = torch.fft.irfft(acc, n=kc.length)[..., :n]
        if kc.block is not None:
            inp[:, kc.block] += y.reshape(B, -1)
        else:
            for t, (sl, _) in enumerate(kc.targets):
                inp[:, sl] += y[:, t]

    def _gate(self) -> torch.Tensor:
        sim = self.sim
        return self._t(np.stack([np.ones(sim.batch), ~sim.in_sacc], 1).astype(sim.model.dtype))  # [1 | gate]

    def advance(self, m: int, tagged: list) -> None:
        """m steps of the whole batch at once (no chunks: the device takes the batch in one piece)."""
        sim, model, torch = self.sim, self.sim.model, self.torch
        r_col, s_sl, on = model.r_col, model.s_sl, model.on  # on t = tanh(β·u/2) = 2f − 1, as numpy's step
        u, block, k0 = self._tu, self.t_block, sim.noise.k
        assert block is not None, "the noise is drawn (reset) before any step"
        extra = self._gate()
        any_sacc = bool(sim.in_sacc.any())
        for j in range(m):
            f = torch.tanh(u * self.t_half_beta)
            fs = f[:, s_sl]
            r = f[:, r_col].cpu().numpy()  # the detector's one device -> host read of the step
            if any_sacc or r.max() >= on:
                if self._detect(sim.t + j + 1, r, fs, tagged):
                    extra = self._gate()
                any_sacc = bool(sim.in_sacc.any())
            self.t_fs_sum += fs
            inp = torch.cat([f @ self.t_pool, extra], 1) @ self.t_W
            self._couplings(f, inp)
            u.mul_(self.t_decay).add_(inp).add_(block[:, k0 + j])

    def _detect(self, t: int, r: np.ndarray, fs: Any, tagged: list) -> bool:
        """Run the simulator's detector on f(r) (a host copy), f(s) and Σ f(s); True if anything changed."""
        sim, model = self.sim, self.sim.model
        start = (r >= model.on) & ~sim.in_sacc & ~sim.done
        end = (r < model.off) & sim.in_sacc
        if not (start.any() or end.any()):
            return False
        acc = self.t_fs_sum.cpu().numpy().copy()
        sim.detect(0, t, start, end, 0.5 * (1.0 + fs.cpu().numpy()), acc, tagged)
        self.t_fs_sum = self._t(acc)
        return True
