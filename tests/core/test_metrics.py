import numpy as np
import pandas as pd
import pytest

from ablate.core.metrics import angle_errors, evaluate_shapes, shape_metrics, summarize


def rotated_about_x(normal_deg: float) -> np.ndarray:
    a = np.radians(normal_deg)
    return np.array([0.0, np.sin(a), np.cos(a)])


def test_angle_errors_are_unoriented_and_scale_free():
    truth = np.array([[0, 0, 1.0]] * 4)
    predicted = np.stack([rotated_about_x(3), -rotated_about_x(30), 5 * rotated_about_x(90), rotated_about_x(180)])
    np.testing.assert_allclose(angle_errors(predicted, truth), [3, 30, 90, 0], atol=1e-9)


def test_zero_prediction_counts_as_ninety_degrees():
    assert angle_errors(np.zeros((1, 3)), np.array([[1.0, 0, 0]]))[0] == pytest.approx(90.0)


def test_shape_metrics_known_answers():
    errors = np.array([0.0, 4.0, 6.0, 12.0])
    m = shape_metrics(errors)
    assert m["rmse"] == pytest.approx(np.sqrt((0 + 16 + 36 + 144) / 4))
    assert m["pgp5_percent"] == pytest.approx(50.0)
    assert m["pgp10_percent"] == pytest.approx(75.0)
    assert m["n_points"] == 4
    # The thresholds are strict: an error of exactly 5 degrees is not under 5.
    assert shape_metrics(np.array([5.0]))["pgp5_percent"] == 0.0


def test_split_means_and_average_over_splits():
    truth = {n: np.tile([0, 0, 1.0], (2, 1)) for n in ("a", "b", "c")}
    predicted = {
        "a": np.stack([rotated_about_x(2)] * 2),  # rmse 2
        "b": np.stack([rotated_about_x(6)] * 2),  # rmse 6
        "c": np.stack([rotated_about_x(20)] * 2),  # rmse 20
    }
    splits = {"None": ["a", "b"], "0.012": ["c"]}
    per_shape = evaluate_shapes(predicted, truth, splits)
    assert list(per_shape.columns) == ["split", "shape", "rmse", "pgp5_percent", "pgp10_percent", "n_points"]
    assert per_shape["rmse"].tolist() == pytest.approx([2, 6, 20])
    summary = summarize(per_shape)
    assert summary["None"]["rmse"] == pytest.approx(4.0)
    assert summary["None"]["pgp5_percent"] == pytest.approx(50.0)
    assert summary["0.012"]["rmse"] == pytest.approx(20.0)
    # Average is the mean of the split values (4 and 20), not of the shapes.
    assert summary["Average"]["rmse"] == pytest.approx(12.0)


def test_missing_or_misshapen_prediction_is_refused():
    truth = {"a": np.zeros((3, 3))}
    with pytest.raises(KeyError, match="'a'"):
        evaluate_shapes({}, truth, {"None": ["a"]})
    with pytest.raises(ValueError, match="a"):
        evaluate_shapes({"a": np.zeros((2, 3))}, truth, {"None": ["a"]})


def test_summarize_keeps_split_order():
    df = pd.DataFrame(
        {"split": ["Stripes", "None"], "shape": ["x", "y"], "rmse": [1.0, 2.0], "pgp5_percent": [0, 0], "pgp10_percent": [0, 0], "n_points": [1, 1]}
    )
    assert list(summarize(df)) == ["Stripes", "None", "Average"]
