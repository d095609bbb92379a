"""ReplayBuffer: FIFO order, demo handling, flags kept apart, column-wise fills, seeded sampling."""

from __future__ import annotations

import pytest
import torch

from gpayn_policies.buffer import ReplayBuffer
from gpayn_policies.errors import ReplayBufferError


def _rows(start: int, n: int, obs_dim: int = 2, action_dim: int = 1) -> dict[str, torch.Tensor]:
    """Rows whose reward is their global index, so positions can be traced."""
    idx = torch.arange(start, start + n, dtype=torch.float32)
    return {
        "obs": idx[:, None].expand(n, obs_dim),
        "action": torch.zeros(n, action_dim),
        "reward": idx,
        "next_obs": idx[:, None].expand(n, obs_dim) + 0.5,
        "terminated": torch.zeros(n, dtype=torch.bool),
        "truncated": torch.zeros(n, dtype=torch.bool),
    }


def _stored_rewards(buffer: ReplayBuffer) -> list[int]:
    return sorted(int(r) for r in buffer.reward[: len(buffer)].tolist())


def test_online_rows_overwrite_the_oldest_demos_first() -> None:
    buffer = ReplayBuffer(10, 2, 1)
    buffer.add_batch(**_rows(0, 6), is_demo=True)  # demos 0..5
    buffer.add_batch(**_rows(100, 4))  # online fills the buffer
    assert buffer.full and buffer.num_demos() == 6
    buffer.add_batch(**_rows(200, 3))
    assert buffer.num_demos() == 3
    assert _stored_rewards(buffer) == [3, 4, 5, 100, 101, 102, 103, 200, 201, 202]
    buffer.add_batch(**_rows(300, 3))  # the remaining demos go before any online row
    assert buffer.num_demos() == 0
    assert _stored_rewards(buffer) == [100, 101, 102, 103, 200, 201, 202, 300, 301, 302]


def test_full_demo_buffer_is_overwritten_from_row_zero_like_the_reference() -> None:
    buffer = ReplayBuffer(5, 2, 1)
    buffer.add_batch(**_rows(0, 5), is_demo=True)
    assert buffer.full and buffer.pos == 0
    buffer.add(**{k: v[0] for k, v in _rows(50, 1).items()})
    assert buffer.reward[0].item() == 50 and not buffer.is_demo[0] and buffer.num_demos() == 4


def test_keep_demos_never_overwrites_demos() -> None:
    buffer = ReplayBuffer(6, 2, 1, keep_demos=True)
    buffer.add_batch(**_rows(0, 2), is_demo=True)
    for start in (100, 200, 300):
        buffer.add_batch(**_rows(start, 3))
    assert buffer.num_demos() == 2
    assert _stored_rewards(buffer) == [0, 1, 202, 300, 301, 302]


def test_keep_demos_rejects_demos_after_online_data() -> None:
    buffer = ReplayBuffer(6, 2, 1, keep_demos=True)
    buffer.add_batch(**_rows(0, 2))
    with pytest.raises(ReplayBufferError, match="demonstrations must be added before any online data"):
        buffer.add_batch(**_rows(10, 2), is_demo=True)


def test_terminated_and_truncated_are_stored_apart() -> None:
    buffer = ReplayBuffer(4, 2, 1)
    rows = _rows(0, 3)
    rows["terminated"] = torch.tensor([True, False, False])
    rows["truncated"] = torch.tensor([False, True, False])
    buffer.add_batch(**rows)
    batch = buffer.as_batch()
    assert batch.terminated.tolist() == [True, False, False]
    assert batch.truncated.tolist() == [False, True, False]


def test_column_wise_fill_equals_row_by_row_fill() -> None:
    chunk = _rows(0, 7)
    chunk["terminated"] = torch.arange(7) % 3 == 0
    chunk["truncated"] = torch.arange(7) % 2 == 0
    by_chunk, by_row = ReplayBuffer(5, 2, 1), ReplayBuffer(5, 2, 1)
    by_chunk.add_batch(**chunk, is_demo=torch.arange(7) < 2)
    for i in range(7):
        by_row.add(**{k: v[i] for k, v in chunk.items()}, is_demo=i < 2)
    for name in ("obs", "action", "reward", "next_obs", "terminated", "truncated", "is_demo"):
        torch.testing.assert_close(getattr(by_chunk, name), getattr(by_row, name))
    assert by_chunk.pos == by_row.pos and len(by_chunk) == len(by_row) == 5


def test_as_batch_lists_rows_oldest_first_after_wrapping() -> None:
    buffer = ReplayBuffer(4, 2, 1)
    buffer.add_batch(**_rows(0, 6))
    assert buffer.as_batch().reward.tolist() == [2, 3, 4, 5]


def test_sample_is_reproducible_with_the_same_generator_seed() -> None:
    buffer = ReplayBuffer(100, 2, 1)
    buffer.add_batch(**_rows(0, 100))
    a = buffer.sample(32, torch.Generator().manual_seed(3)).reward
    b = buffer.sample(32, torch.Generator().manual_seed(3)).reward
    c = buffer.sample(32, torch.Generator().manual_seed(4)).reward
    torch.testing.assert_close(a, b)
    assert not torch.equal(a, c)
    assert buffer.sample(8).obs.dtype == torch.float32


def test_sample_only_draws_stored_rows_and_half_precision_obs_come_back_float32() -> None:
    buffer = ReplayBuffer(100, 2, 1, obs_dtype=torch.float16)
    buffer.add_batch(**_rows(0, 10))
    batch = buffer.sample(500, torch.Generator().manual_seed(0))
    assert batch.reward.max().item() <= 9 and batch.obs.dtype == torch.float32
    torch.testing.assert_close(batch.next_obs[:, 0], batch.reward + 0.5)


def test_shape_mismatch_names_the_column() -> None:
    buffer = ReplayBuffer(10, 2, 1)
    rows = _rows(0, 3)
    rows["action"] = torch.zeros(3, 4)
    with pytest.raises(ReplayBufferError, match=r"action: expected \(3, 1\), got \(3, 4\)"):
        buffer.add_batch(**rows)


def test_sampling_an_empty_buffer_raises() -> None:
    with pytest.raises(ReplayBufferError, match="empty"):
        ReplayBuffer(10, 2, 1).sample(4)


def test_extend_with_keep_demos_protects_the_demo_rows_of_a_mixed_batch() -> None:
    source = ReplayBuffer(6, 2, 1)
    source.add_batch(**_rows(0, 3), is_demo=True)
    source.add_batch(**_rows(10, 3))
    target = ReplayBuffer(5, 2, 1, keep_demos=True)
    target.extend(source.as_batch())
    target.add_batch(**_rows(20, 4))
    assert target.num_demos() == 3
    assert _stored_rewards(target) == [0, 1, 2, 22, 23]
