"""Preallocated torch-tensor replay buffer with terminated/truncated kept apart and a per-row demo tag.

Rows are written first-in-first-out into a circular array. Demonstrations are loaded before any online data, so once
the buffer is full the online rows overwrite the demos first, oldest first: this is G-PAYN's reference behaviour
(the 1M-transition demo buffer *is* the agent buffer, and every demo is gone after 1M online steps).
``keep_demos=True`` is the alternative: demo rows form a protected prefix and online rows recycle the rest only.

Actions are stored in the scaled box [-1, 1]^A (demos too), observations as flat float vectors; ``obs_dtype`` can be
``torch.float16`` to halve the memory of 1M x 2583-D (CLIP + proprioception) observations; samples are float32.

Two sampling options serve the core's levers (``SACConfig``): ``demo_rows`` draws a fixed number of each batch's rows
from the kept demos (``demo_fraction``), and a buffer built with ``n_step`` > 1 returns n-step transitions, summed at
sample time along consecutive rows (``transitions``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import torch
from torch import Tensor

from gpayn_policies.errors import ReplayBufferError

ArrayLike = Tensor | np.ndarray | float | bool
_NUMPY_DTYPES = {torch.float32: np.float32, torch.float16: np.float16, torch.bool: np.bool_}


@dataclass(frozen=True, slots=True)
class Batch:
    """A set of transitions: float32 ``obs``/``next_obs`` (B, D), ``action`` (B, A), ``reward`` (B,), and bool
    ``terminated`` (MDP end: no bootstrap), ``truncated`` (time limit: bootstrap) and ``is_demo`` (source tag) (B,)."""

    obs: Tensor
    action: Tensor
    reward: Tensor
    next_obs: Tensor
    terminated: Tensor
    truncated: Tensor
    is_demo: Tensor
    discount: Tensor | None = None
    """Per-row gamma**k of n-step transitions (``reward`` sums k steps, ``next_obs`` is the state after them);
    None: one-step rows, which the TD target discounts by gamma."""

    def __len__(self) -> int:
        return self.obs.shape[0]

    def cat(self, other: Batch) -> Batch:
        """Rows of ``self`` followed by rows of ``other`` (both one-step, or both n-step)."""
        if (self.discount is None) != (other.discount is None):
            raise ReplayBufferError("cannot concatenate one-step rows with n-step rows")

        def joined(name: str) -> Tensor | None:
            mine = getattr(self, name)
            return None if mine is None else torch.cat([mine, getattr(other, name)])

        return Batch(*(joined(f.name) for f in fields(Batch)))


ROW_FIELDS = ("obs", "action", "reward", "next_obs", "terminated", "truncated", "is_demo")
"""The ``Batch`` fields a buffer stores per row, in ``add_batch``'s order (``discount`` is computed when sampling)."""


class ReplayBuffer:
    """Circular FIFO store of transitions on ``device``; ``sample`` draws uniformly with replacement.

    ``n_step`` > 1 (with ``gamma``): every transition drawn sums the rewards of up to ``n_step`` consecutive rows
    (``transitions``).
    """

    def __init__(
        self,
        capacity: int,
        obs_dim: int,
        action_dim: int,
        device: torch.device | str = "cpu",
        obs_dtype: torch.dtype = torch.float32,
        keep_demos: bool = False,
        n_step: int = 1,
        gamma: float | None = None,
    ) -> None:
        if capacity <= 0 or obs_dim <= 0 or action_dim <= 0:
            raise ReplayBufferError(
                f"capacity, obs_dim and action_dim must be > 0, got {capacity}, {obs_dim}, {action_dim}"
            )
        if n_step < 1 or (n_step > 1 and gamma is None):
            raise ReplayBufferError(f"n_step must be >= 1 and n_step > 1 needs gamma; got n_step={n_step}, "
                                    f"gamma={gamma}")
        self.n_step = n_step
        self.gamma = gamma
        self.capacity = capacity
        self.obs_dim = obs_dim
        self.action_dim = action_dim
        self.device = torch.device(device)
        self.keep_demos = keep_demos
        # empty, not zeros: only written rows are ever read, and untouched pages of a 1M x 2583 buffer (20 GB in
        # fp32) then cost no memory until the run fills them
        self.obs = torch.empty(capacity, obs_dim, dtype=obs_dtype, device=self.device)
        self.next_obs = torch.empty(capacity, obs_dim, dtype=obs_dtype, device=self.device)
        self.action = torch.zeros(capacity, action_dim, dtype=torch.float32, device=self.device)
        self.reward = torch.zeros(capacity, dtype=torch.float32, device=self.device)
        self.terminated = torch.zeros(capacity, dtype=torch.bool, device=self.device)
        self.truncated = torch.zeros(capacity, dtype=torch.bool, device=self.device)
        self.is_demo = torch.zeros(capacity, dtype=torch.bool, device=self.device)
        # On the CPU, rows are written through NumPy views of the same memory: one add_batch of a vector step then
        # costs ~15 us instead of ~0.2 ms of torch dispatch (7 as_tensor + 7 sliced copy_), every env step
        self._views = ({k: getattr(self, k).numpy() for k in self._COLUMNS}
                       if self.device.type == "cpu" and obs_dtype in _NUMPY_DTYPES else None)
        self._protected = 0  # rows [0, _protected) are demos that keep_demos never overwrites
        self._pos = 0  # next row to write
        self._size = 0  # valid rows are [0, _size): the buffer fills from row 0 before it wraps

    def __len__(self) -> int:
        return self._size

    @property
    def pos(self) -> int:
        """Index of the next row to be written."""
        return self._pos

    @property
    def full(self) -> bool:
        return self._size == self.capacity

    def num_demos(self) -> int:
        """Number of demo rows still stored (one host sync; for logging)."""
        return int(self.is_demo[: self._size].sum())

    def add(
        self,
        obs: ArrayLike,
        action: ArrayLike,
        reward: ArrayLike,
        next_obs: ArrayLike,
        terminated: ArrayLike,
        truncated: ArrayLike,
        is_demo: bool = False,
    ) -> None:
        """Store one transition (obs (D,), action (A,), scalars for the rest)."""
        self.add_batch(
            torch.as_tensor(obs).reshape(1, -1),
            torch.as_tensor(action).reshape(1, -1),
            torch.as_tensor(reward).reshape(1),
            torch.as_tensor(next_obs).reshape(1, -1),
            torch.as_tensor(terminated).reshape(1),
            torch.as_tensor(truncated).reshape(1),
            is_demo,
        )

    def add_batch(
        self,
        obs: ArrayLike,
        action: ArrayLike,
        reward: ArrayLike,
        next_obs: ArrayLike,
        terminated: ArrayLike,
        truncated: ArrayLike,
        is_demo: ArrayLike = False,
    ) -> None:
        """Store N transitions given column-wise: obs/next_obs (N, D), action (N, A), reward/flags (N,).

        ``is_demo`` is one bool for the whole chunk or an (N,) bool array. With ``keep_demos`` a demo chunk must come
        before any online data and is appended to the protected prefix.
        """
        cols = self._columns(obs, action, reward, next_obs, terminated, truncated, is_demo)
        n = cols["obs"].shape[0]
        if n == 0:
            return
        if self.keep_demos and bool(cols["is_demo"].all()):
            self._add_protected(cols, n)
            return
        if self.keep_demos and bool(cols["is_demo"].any()):
            raise ReplayBufferError("with keep_demos, add demo rows and online rows in separate add_batch calls")
        region = self.capacity - self._protected
        if region == 0:
            raise ReplayBufferError(
                f"no room for online rows: all {self.capacity} rows hold protected demos (keep_demos=True); "
                "use a larger capacity or fewer demos"
            )
        if n > region:  # FIFO: only the newest `region` rows survive; skip the others but keep their positions
            skip = n - region
            cols = {k: v[skip:] for k, v in cols.items()}
            self._pos = self._protected + (self._pos - self._protected + skip) % region
            n = region
        first = min(n, self.capacity - self._pos)
        self._write(cols, slice(0, first), self._pos)
        if n > first:
            self._write(cols, slice(first, n), self._protected)
        self._pos = self._protected + (self._pos - self._protected + n) % region
        self._size = min(self._size + n, self.capacity)

    def sample(self, batch_size: int, generator: torch.Generator | None = None, demo_rows: int = 0) -> Batch:
        """``batch_size`` transitions drawn uniformly with replacement; ``generator`` must live on the buffer's device.

        ``demo_rows`` > 0 (a ``keep_demos`` buffer; ``demo_fraction``): exactly that many come from the kept demos and
        the rest from the online rows, online rows first. While fewer online rows are stored than that rest, the
        batch takes one draw per stored online row and fills up with demos, so no early online row is drawn more
        often than it will be later: all demos before the first env step, which lets such a run learn from step 0.
        """
        if self._size == 0:
            raise ReplayBufferError("cannot sample from an empty replay buffer")
        if not demo_rows:
            return self.transitions(torch.randint(0, self._size, (batch_size,), generator=generator,
                                                  device=self.device))
        if not self.keep_demos or self._protected == 0 or not 0 < demo_rows <= batch_size:
            raise ReplayBufferError(f"demo_rows={demo_rows} of {batch_size} needs 0 < demo_rows <= batch_size and a "
                                    f"keep_demos buffer holding demos ({self._protected} kept)")
        online = self._size - self._protected
        n_online = min(batch_size - demo_rows, online)
        online_idx = self._protected + torch.randint(0, max(online, 1), (n_online,), generator=generator,
                                                     device=self.device)
        demo_idx = torch.randint(0, self._protected, (batch_size - n_online,), generator=generator, device=self.device)
        return self.transitions(torch.cat([online_idx, demo_idx]))

    def transitions(self, idx: Tensor) -> Batch:
        """The transitions that start at rows ``idx``: the stored rows, or with ``n_step`` > 1 their n-step sums.

        An n-step transition from row i follows the rows written after it (``_successor``) for up to n - 1 more steps:
        reward = sum_m gamma**m r_m over the k <= n steps taken, next_obs / terminated / truncated those of its last
        row, discount = gamma**k. It stops after a terminated row (no bootstrap) or a truncated one (bootstrap from
        the real state at the cut), and where the next row does not continue the episode. All rows advance together,
        one vectorised step at a time; each step gathers two more (B, D) observation blocks for the continuity check
        (measured on one CPU core, 256 rows of 2583-D observations: 14 ms at n = 3 instead of 3 ms).
        """
        if self.n_step == 1:
            return self._gather(idx)
        last, reward, discount = idx, self.reward[idx], torch.full(idx.shape, self.gamma, device=self.device)
        going = ~(self.terminated[idx] | self.truncated[idx])
        for _ in range(self.n_step - 1):
            nxt, linked = self._successor(last)
            going = going & linked
            reward = torch.where(going, reward + discount * self.reward[nxt], reward)
            discount = torch.where(going, discount * self.gamma, discount)
            last = torch.where(going, nxt, last)
            going = going & ~(self.terminated[nxt] | self.truncated[nxt])
        return Batch(obs=self.obs[idx].float(), action=self.action[idx], reward=reward,
                     next_obs=self.next_obs[last].float(), terminated=self.terminated[last],
                     truncated=self.truncated[last], is_demo=self.is_demo[idx], discount=discount)

    def as_batch(self) -> Batch:
        """Every stored row, oldest first (a copy), e.g. to seed another buffer with ``add_batch``."""
        ring = torch.arange(self._protected, self._size, device=self.device)
        if self.full:
            ring = ring.roll(-(self._pos - self._protected))
        idx = torch.cat([torch.arange(self._protected, device=self.device), ring])
        return self._gather(idx)

    def extend(self, rows: Batch) -> None:
        """``add_batch`` with the rows of a ``Batch`` (keeps their ``is_demo`` tags); one-step rows only."""
        if rows.discount is not None:
            raise ReplayBufferError("n-step samples cannot be stored; extend with one-step rows (e.g. as_batch())")
        if self.keep_demos and bool(rows.is_demo.any()) and not bool(rows.is_demo.all()):
            demo = rows.is_demo
            self.add_batch(*(getattr(rows, name)[demo] for name in ROW_FIELDS))
            self.add_batch(*(getattr(rows, name)[~demo] for name in ROW_FIELDS))
            return
        self.add_batch(*(getattr(rows, name) for name in ROW_FIELDS))

    # --- internals ------------------------------------------------------------------------------------------------
    _COLUMNS = ("obs", "next_obs", "action", "reward", "terminated", "truncated", "is_demo")

    def state_tensors(self) -> dict[str, Tensor]:
        """The stored rows and write position as plain tensors (for a safetensors checkpoint)."""
        out = {k: getattr(self, k)[: self._size] for k in self._COLUMNS}
        out["counters"] = torch.tensor([self._pos, self._size, self._protected, self.capacity], dtype=torch.int64)
        return out

    def load_state_tensors(self, state: dict[str, Tensor]) -> None:
        """Inverse of ``state_tensors``; the capacity must match."""
        pos, size, protected, capacity = (int(x) for x in state["counters"])
        if capacity != self.capacity:
            raise ReplayBufferError(f"saved buffer has capacity {capacity}, this one {self.capacity}")
        for k in self._COLUMNS:
            getattr(self, k)[:size] = state[k].to(self.device, getattr(self, k).dtype)
        self._pos, self._size, self._protected = pos, size, protected

    def _gather(self, idx: Tensor) -> Batch:
        return Batch(
            obs=self.obs[idx].float(),
            action=self.action[idx],
            reward=self.reward[idx],
            next_obs=self.next_obs[idx].float(),
            terminated=self.terminated[idx],
            truncated=self.truncated[idx],
            is_demo=self.is_demo[idx],
        )

    def _successor(self, rows: Tensor) -> tuple[Tensor, Tensor]:
        """The row written right after each of ``rows``, and whether it continues that row's episode.

        It does not when it lies past the end of the kept demo prefix (the demos never run into online rows), on the
        write position (the ring's oldest row, or an unwritten one), in the other source (demo vs online), or when
        its observation differs from this row's next observation: that also cuts where the loop restarted the
        episodes after an evaluation or dropped an unlearnable end frame, and between the interleaved rows of
        several envs.
        """
        protected, ring = self._protected, max(self.capacity - self._protected, 1)
        in_prefix = rows < protected
        nxt = torch.where(in_prefix, (rows + 1) % self.capacity, protected + (rows - protected + 1) % ring)
        linked = torch.where(in_prefix, rows + 1 < protected, nxt != self._pos)
        linked &= self.is_demo[nxt] == self.is_demo[rows]
        linked &= (self.next_obs[rows] == self.obs[nxt]).all(dim=1)
        return nxt, linked

    def _add_protected(self, cols: dict[str, Tensor], n: int) -> None:
        if self._size > self._protected:
            raise ReplayBufferError(
                "with keep_demos=True, demonstrations must be added before any online data "
                f"({self._size - self._protected} online rows are already stored)"
            )
        if self._protected + n > self.capacity:
            raise ReplayBufferError(
                f"{n} demo rows do not fit: {self._protected} of {self.capacity} rows already hold protected demos"
            )
        self._write(cols, slice(0, n), self._protected)
        self._protected += n
        self._pos = self._protected % self.capacity
        self._size = self._protected

    def _write(self, cols: dict[str, Tensor | np.ndarray], rows: slice, start: int) -> None:
        stop = start + (rows.stop - rows.start)
        for name, value in cols.items():
            if self._views is not None:
                self._views[name][start:stop] = value[rows]
            else:
                getattr(self, name)[start:stop].copy_(value[rows])

    def _columns(self, obs, action, reward, next_obs, terminated, truncated, is_demo) -> dict[str, Tensor | np.ndarray]:
        """The inputs as arrays of the stored dtypes: NumPy when rows are written through views, else tensors."""
        def column(x: ArrayLike, dtype: torch.dtype) -> Tensor | np.ndarray:
            if self._views is not None:
                return np.asarray(x.cpu() if isinstance(x, Tensor) else x, dtype=_NUMPY_DTYPES[dtype])
            return torch.as_tensor(x, dtype=dtype, device=self.device)

        cols = {
            "obs": column(obs, self.obs.dtype),
            "action": column(action, torch.float32),
            "reward": column(reward, torch.float32),
            "next_obs": column(next_obs, self.obs.dtype),
            "terminated": column(terminated, torch.bool),
            "truncated": column(truncated, torch.bool),
        }
        if cols["obs"].ndim != 2:
            raise ReplayBufferError(f"add_batch needs obs of shape (N, {self.obs_dim}), got {tuple(cols['obs'].shape)}")
        n = cols["obs"].shape[0]
        demo = column(is_demo, torch.bool)
        cols["is_demo"] = demo.reshape(1).repeat(n) if demo.ndim == 0 else demo
        expected = {
            "obs": (n, self.obs_dim),
            "action": (n, self.action_dim),
            "reward": (n,),
            "next_obs": (n, self.obs_dim),
            "terminated": (n,),
            "truncated": (n,),
            "is_demo": (n,),
        }
        bad = [f"{k}: expected {expected[k]}, got {tuple(v.shape)}" for k, v in cols.items() if v.shape != expected[k]]
        if bad:
            raise ReplayBufferError(
                "add_batch needs obs/next_obs (N, D), action (N, A) and reward/terminated/truncated/is_demo (N,) "
                f"with D={self.obs_dim}, A={self.action_dim}; " + "; ".join(bad)
            )
        return cols
