"""The measure registry: every registered measure is a Study that builds, computes and validates
the same way; an unknown name is refused with the valid ones."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import fta
from fta.errors import OptionError, PointsError, RobotError
from fta.measures import registry
from fta.measures.base import LossResult, Study
from fta.measures.registry import MEASURES, MeasureSpec, measure, slowest

#: Example 2's task points (planar3r, joint 1 passive): feasible around 135 deg.
POINTS = np.array([[-0.3, 0.3], [-0.3, 0.6], [-0.6, 0.3], [-0.6, 0.6]])
SPECS = list(MEASURES.values())


def _manipulability_joint1() -> float:
    """Eq. (3), (11) for joint 1 passive: the mean of 1 - w_1 / w over q2, q3 by quadrature, with
    w_1 = l2 l3 |sin q3| and w^2 the sum of the squared 2 x 2 minors (Example 3, l = 0.3)."""
    g = np.linspace(-np.pi, np.pi, 400, endpoint=False) + np.pi / 400
    q2, q3 = np.meshgrid(g, g, indexing="ij")
    s2, s3, s23 = np.sin(q2), np.sin(q3), np.sin(q2 + q3)
    w = 0.09 * np.sqrt(s3**2 + (s3 + s23) ** 2 + (s2 + s23) ** 2)
    return float(np.mean(1 - 0.09 * np.abs(s3) / w))


def _reachability_joint1(lock: float) -> float:
    """Eq. (6)-(7): both workspaces are disks (radius 0.9 about the base; 0.6 about the joint-2
    origin at the lock), so each point's distance to the boundary is the radius less its
    distance to the centre."""
    centre = 0.3 * np.array([math.cos(lock), math.sin(lock)])
    locked = np.sum(0.6 - np.linalg.norm(POINTS - centre, axis=1))
    return float(1 - locked / np.sum(0.9 - np.linalg.norm(POINTS, axis=1)))


#: Each measure's loss for planar3r with joint 1 locked at 135 deg, by a closed form (Example 1:
#: 1 - 4 l2 l3 / (l1 + l2 + l3)^2 at any lock; Examples 2 and 3); a new measure adds its own.
EXACT = {"manipulability": _manipulability_joint1(),
         "workspace": 1 - 4 * 0.09 / 0.81,
         "reachability": _reachability_joint1(math.radians(135))}


def _create(spec: MeasureSpec, arm: fta.Arm, passive: list[str], **kw) -> Study:
    return spec.create(arm, passive, samples=kw.pop("samples", 200), points=POINTS, **kw)


def test_fixed_order():
    assert list(MEASURES) == ["manipulability", "workspace", "reachability"]


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.name)
def test_spec_is_complete(spec):
    assert isinstance(spec, MeasureSpec)
    assert issubclass(spec.study, Study) and spec.study is not Study
    assert spec.name and spec.title and spec.summary
    assert spec.name == spec.study.measure and spec.title.startswith(spec.name)
    assert re.search(r"\(Eq\. [\d, ]+\)$", spec.summary)
    assert spec.rate == spec.study.rate > 0
    assert measure(spec.name) is spec


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.name)
def test_create_and_compute(spec, planar3r):
    study = _create(spec, planar3r, ["joint1"])
    assert isinstance(study, spec.study)
    assert study.task == "planar" and study.seed == 0 and study.note is None
    assert study.samples == 200
    lock = math.radians(135)
    loss, err = study.losses(np.array([[lock], [0.0]]))
    assert loss.shape == err.shape == (2,)
    # within 4 error bars of the closed form, the error bar small enough to mean something
    assert abs(loss[0] - EXACT[spec.name]) <= 4 * err[0] + 1e-9 and err[0] < 0.03
    # joint 1 turns the whole arm: the same loss at 0, or infeasible (a point out of reach)
    if spec.needs_points:
        assert np.isnan(loss[1])
    else:
        assert loss[1] == pytest.approx(loss[0], abs=1e-12)
    result = study.result([lock])
    assert isinstance(result, LossResult)
    assert result.measure == spec.name and result.loss == loss[0] and result.stderr == err[0]
    assert dict(result.lock) == {"joint1": lock}
    assert (result.index is not None) == spec.has_index


def test_create_passes_only_what_the_study_takes(planar3r):
    # workspace has no index and no points: neither reaches it (a typo is the caller's to catch)
    ws = MEASURES["workspace"].create(planar3r, ["joint2"], index="?", samples=100, points=POINTS)
    assert ws.index is None
    man = MEASURES["manipulability"].create(planar3r, ["joint2"], index="min_singular",
                                            samples=100)
    assert man.index == "min_singular"
    with pytest.raises(OptionError, match=r"^measure 'reachability' needs task points "
                                          r"\(--points FILE\)$"):
        MEASURES["reachability"].create(planar3r, ["joint1"], samples=100)
    with pytest.raises(PointsError, match="columns; the task needs 2"):
        MEASURES["reachability"].create(planar3r, ["joint1"], samples=100,
                                        points=np.zeros((2, 3)))


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.name)
@pytest.mark.parametrize(("passive", "kw", "error", "message"), [
    (["joint1", "joint1"], {}, OptionError, "a passive joint is named twice"),
    (["joint1", "joint2", "joint3"], {}, OptionError,
     "all 3 joints of 'planar3r' are passive; one must stay active"),
    (["elbow"], {}, RobotError, "joint 'elbow' not found"),
    (["joint1"], {"task": "cartesian"}, OptionError, "unknown task 'cartesian'"),
    (["joint1"], {"samples": 0}, OptionError, "samples must be a positive integer; got 0"),
    (["joint1"], {"seed": -1}, OptionError, "seed must be a non-negative integer; got -1"),
])
def test_every_measure_validates_the_same_way(spec, planar3r, passive, kw, error, message):
    with pytest.raises(error, match=re.escape(message)):
        _create(spec, planar3r, passive, **kw)


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.name)
def test_absurd_samples_name_the_cost(spec, planar3r):
    sampled = spec.study.sampled_as or spec.name  # reachability samples a workspace
    rate = MEASURES[sampled].rate
    with pytest.raises(OptionError, match=rf"the {sampled} measure evaluates about "
                                          rf"{rate / 1e6:g} M samples/s per core"):
        _create(spec, planar3r, ["joint1"], samples=10**9)
    with pytest.raises(OptionError, match=rf"the {spec.name} measure evaluates"):
        spec.check_samples(10**9)
    assert spec.check_samples(np.int64(5)) == 5


def test_unknown_measure_names_the_valid_ones():
    with pytest.raises(OptionError) as info:
        measure("nope")
    assert str(info.value) == ("unknown measure 'nope'; measures are: manipulability, workspace, "
                               "reachability")
    assert info.value.option == "measure" and info.value.value == "nope"
    assert info.value.choices == tuple(MEASURES)


def test_slowest():
    assert slowest(["manipulability"]).name == "manipulability"
    assert slowest(["reachability", "manipulability"]).name == "reachability"
    # a tie goes to the first registered, whatever the order asked
    assert slowest(["reachability", "workspace"]).name == "workspace"
    with pytest.raises(OptionError, match="no measure given"):
        slowest([])


def test_public_names():
    assert fta.MEASURES is registry.MEASURES
    assert not hasattr(fta, "Estimate")
    for name in fta.__all__:
        assert hasattr(fta, name), name
