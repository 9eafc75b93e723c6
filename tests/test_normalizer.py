"""RunningNormalizer: statistics against NumPy, clipping, the std floor, state round trip, MPI combination."""

import warnings

import numpy as np
import torch

from ideas.normalizer import RunningNormalizer


def test_mean_and_std_match_numpy_over_several_updates():
    rng = np.random.default_rng(0)
    data = rng.normal([1.0, -3.0, 10.0], [0.5, 2.0, 4.0], size=(300, 3))
    norm = RunningNormalizer(3, clip=100.0)
    for chunk in np.split(data, [7, 120, 121]):
        norm.update(chunk)
    np.testing.assert_allclose(norm.mean, data.mean(0), rtol=1e-6)
    np.testing.assert_allclose(norm.std, data.std(0), rtol=1e-5)
    np.testing.assert_allclose(norm(data), (data - data.mean(0)) / data.std(0), rtol=1e-4, atol=1e-5)


def test_normalised_values_are_clipped():
    norm = RunningNormalizer(1, clip=2.0)
    norm.update(np.array([[-1.0], [1.0]]))  # mean 0, std 1
    np.testing.assert_array_equal(norm(np.array([[-7.0], [0.5], [3.0]])), [[-2.0], [0.5], [2.0]])


def test_constant_features_use_the_std_floor():
    norm = RunningNormalizer(2, eps=0.01)
    norm.update(np.array([[4.0, 0.0], [4.0, 2.0]]))
    np.testing.assert_allclose(norm.std, [0.01, 1.0])
    np.testing.assert_allclose(norm(np.array([4.03, 1.0])), [3.0, 0.0], rtol=1e-5)


def test_state_round_trip_restores_the_statistics():
    norm = RunningNormalizer(3)
    norm.update(np.random.default_rng(1).normal(size=(50, 3)))
    copy = RunningNormalizer(3)
    copy.load_state_dict(norm.state_dict())
    np.testing.assert_array_equal(copy.mean, norm.mean)
    np.testing.assert_array_equal(copy.std, norm.std)
    assert copy.count == norm.count == 50


def test_state_read_back_from_a_checkpoints_tensors_is_restored_silently_and_kept_apart():
    """A checkpoint stores the arrays as tensors: loading them warns of nothing, and updating the restored
    normaliser leaves the loaded tensors as they were."""
    norm = RunningNormalizer(2)
    norm.update(np.array([[1.0, 2.0], [3.0, 6.0]]))
    tensors = {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in norm.state_dict().items()}
    copy = RunningNormalizer(2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        copy.load_state_dict(tensors)
    np.testing.assert_array_equal(copy.mean, [2.0, 4.0])
    copy.update(np.array([[5.0, 10.0]]))
    np.testing.assert_array_equal(tensors["sum"].numpy(), [4.0, 8.0])


def test_workers_combine_their_sums_into_the_statistics_of_all_data(monkeypatch):
    """Under MPI the update all-reduces (sum, sum of squares, count); simulate a second worker's data."""
    other = np.array([[10.0], [12.0], [14.0]])
    mine = np.array([[0.0], [2.0]])

    def allreduce_sum(local):
        theirs = np.concatenate([other.sum(0), np.square(other).sum(0), [other.shape[0]]])
        return local + theirs

    monkeypatch.setattr("ideas.normalizer.mpi.allreduce_sum", allreduce_sum)
    norm = RunningNormalizer(1)
    norm.update(mine)
    both = np.concatenate([mine, other])
    np.testing.assert_allclose(norm.mean, both.mean(0))
    np.testing.assert_allclose(norm.std, both.std(0), rtol=1e-6)
    assert norm.count == 5
