"""Survey and POD results as plain arrays always, as pandas DataFrames when pandas is installed, and a typed error
naming pandas when it is not (its absence simulated; made-up results: no estimates run)."""

import sys

import numpy as np
import pytest

from minefinder import pod, survey
from minefinder.base.errors import EstimateError, MinefinderError, MissingDependencyError
from minefinder.survey.objects import OBJECT_COLUMNS
from minefinder.survey.result import RESULT_COLUMNS


def _estimate(depth=None):
    echoes = [] if depth is None else [{"depth": depth, "depth_interval": [depth - 0.2, depth + 0.2],
                                        "reflector": "light", "mass_ratio": 0.5, "mass_ratio_interval": [0.4, 0.6],
                                        "snr": 9.0}]
    return {"detected": bool(echoes), "echoes": echoes, "bottom": {"depth": 700.0},
            "searched_depths": [20.0, 680.0], "warnings": [], "notes": [], "snr": 9.0}


@pytest.fixture
def survey_result(tmp_path):
    records = [{"record": f"p{i}.csv", "x": 0.5 * i, "y": 0.0, "estimate": _estimate(d), "error": None}
               for i, d in enumerate((300.0, 300.1, None))]
    records.append({"record": "bad.csv", "x": 1.5, "y": 0.0, "estimate": None,
                    "error": {"type": "SignalError", "message": "unreadable", "final": True}})
    return survey.build_result(tmp_path, records, depth_tolerance=0.5)


@pytest.fixture
def pod_result():
    cells = [{"depth": 300, "mass_ratio": 0.5, "trials": 4, "detections": 3, "pod": 0.75, "pod_low": 0.19,
              "pod_high": 0.99, "depth_bias": 0.01, "depth_rmse": 0.02, "failed": 0},
             {"depth": None, "mass_ratio": None, "trials": 4, "detections": 0, "pod": 0.0, "pod_low": 0.0,
              "pod_high": 0.6, "depth_bias": None, "depth_rmse": None, "failed": 0}]
    trials = [{"depth": 300, "mass_ratio": 0.5, "trial": 0, "detected": True, "hit": True}]
    return pod.PodResult(cells=cells, trials=trials, false_alarm=1e-3)


def test_to_dataframe_with_pandas(survey_result, pod_result):
    pd = pytest.importorskip("pandas")
    df = survey_result.to_dataframe()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == list(RESULT_COLUMNS)
    assert list(df["record"]) == ["p0.csv", "p1.csv", "p2.csv", "bad.csv"]
    assert list(df["status"]) == ["detected", "detected", "none", "failed"]
    assert df["depth"].iloc[0] == 300.0 and df["depth"].isna().iloc[2]
    objects = survey_result.to_dataframe("objects")
    assert list(objects.columns) == list(OBJECT_COLUMNS) and len(objects) == 1 and objects["probes"].iloc[0] == 2
    cells = pod_result.to_dataframe()
    assert len(cells) == 2 and cells["pod"].iloc[0] == 0.75
    assert len(pod_result.to_dataframe("trials")) == 1


def test_without_pandas_the_arrays_work_and_to_dataframe_names_pandas(survey_result, pod_result, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)          # `import pandas` now fails as if not installed
    cols = survey_result.columns()
    assert set(cols) == set(RESULT_COLUMNS)
    assert list(cols["status"]) == ["detected", "detected", "none", "failed"]
    assert cols["depth"].dtype == float and cols["depth"][0] == 300.0 and np.isnan(cols["depth"][2:]).all()
    assert survey_result.objects[0]["probes"] == 2
    for call in (survey_result.to_dataframe, lambda: survey_result.to_dataframe("objects"), pod_result.to_dataframe):
        with pytest.raises(MissingDependencyError, match=r"needs pandas \(pip install pandas\)") as exc:
            call()
        assert isinstance(exc.value, MinefinderError) and isinstance(exc.value, ImportError)
    assert "columns()" in str(pytest.raises(ImportError, survey_result.to_dataframe).value)
    assert ".cells or .trials" in str(pytest.raises(ImportError, pod_result.to_dataframe).value)


def test_to_dataframe_refuses_an_unknown_table(survey_result, pod_result, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)          # refused before pandas is looked for
    for call, name in ((survey_result.to_dataframe, "'results' or 'objects'"), (pod_result.to_dataframe,
                                                                                  "'cells' or 'trials'")):
        with pytest.raises(EstimateError, match=name) as exc:
            call("rows")
        assert exc.value.parameter == "what"
