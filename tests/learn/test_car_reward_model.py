"""The car reward model: the numpy forward pass equals the torch network; the file format
round-trips and refuses files that are not a model of a version this build reads."""

import numpy as np
import pytest

from peg_studio.errors import PegError
from peg_studio.learn.car_reward_model import MODEL_VERSION, CarRewardModel, build_network


@pytest.fixture
def model():
    """An unfitted model over x and y on a 30 m x 25 m workspace: seeded random weights."""
    import torch

    torch.manual_seed(0)
    return CarRewardModel(
        features=("x", "y"),
        low=np.array([0.0, 0.0]),
        high=np.array([30.0, 25.0]),
        input_mean=np.array([0.5, 0.4]),
        input_std=np.array([0.3, 0.2]),
        hidden=(16, 8),
        network=build_network(2, (16, 8)),
        fit_info={"seed": 0, "final_mse": 0.01},
    )


def test_numpy_prediction_matches_the_torch_network(model):
    import torch

    points = np.random.default_rng(0).uniform([0, 0], [30, 25], size=(50, 2))
    standardized = ((points - model.low) / (model.high - model.low) - model.input_mean) / (
        model.input_std
    )
    with torch.no_grad():
        expected = model.network(torch.as_tensor(standardized, dtype=torch.float32))
    np.testing.assert_allclose(model.predict(points), expected.numpy()[:, 0], atol=1e-5)
    assert model.predict([3.0, 4.0]).shape == (1,)
    assert model.predict_signals({"x": 3.0, "y": 4.0, "v": 1.0}) == pytest.approx(
        float(model.predict([3.0, 4.0])[0])
    )


def test_prediction_names_the_features_it_takes(model):
    with pytest.raises(PegError, match=r"takes 2 features \(x, y\), got 3"):
        model.predict([[1.0, 2.0, 3.0]])


def test_save_and_load_round_trip(model, tmp_path):
    path = model.save(tmp_path / "reward" / "car_reward.pt")
    loaded = CarRewardModel.load(path)
    points = np.array([[4.0, 5.0], [26.0, 21.0]])
    np.testing.assert_array_equal(loaded.predict(points), model.predict(points))
    assert loaded.features == ("x", "y") and loaded.hidden == (16, 8)
    assert loaded.fit_info == model.fit_info


def test_load_rejects_other_files(tmp_path):
    with pytest.raises(PegError, match="no such car reward model file"):
        CarRewardModel.load(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_text("not a model")
    with pytest.raises(PegError, match="not a PeG Studio car reward model"):
        CarRewardModel.load(junk)


def test_load_refuses_a_version_it_does_not_read(model, tmp_path):
    import torch

    path = model.save(tmp_path / "car_reward.pt")
    document = torch.load(path, weights_only=True)
    document["version"] = MODEL_VERSION + 1
    torch.save(document, path)
    with pytest.raises(PegError, match=f"version {MODEL_VERSION + 1} is not supported"):
        CarRewardModel.load(path)


class _WritesMarker:
    """A pickle whose loading creates the file `path` (what a hostile model would do)."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_a_reward_model_holding_a_pickle_is_refused_without_running_it(tmp_path):
    import torch

    marker, hostile = tmp_path / "ran", tmp_path / "car_reward.pt"
    torch.save({"format": "x", "state_dict": _WritesMarker(marker)}, hostile)
    with pytest.raises(PegError, match="not a PeG Studio car reward model") as refused:
        CarRewardModel.load(hostile)
    assert not marker.exists()
    assert "\n" not in str(refused.value)
