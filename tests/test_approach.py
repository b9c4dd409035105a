"""Approach segmentation: several approaches in one file, go-arounds, overrides."""

from __future__ import annotations

import pandas as pd
import pytest

from specmon.adapters import read_tracks
from specmon import signals as S
from specmon.approach import find_approaches
from specmon.aircraft import profile
from specmon.checker import CheckOptions, check_trace
from specmon.errors import NoApproachError
from specmon.quality import clean
from specmon.runways import RunwayDatabase
from specmon.spec import load_spec

from datapaths import OPENSKY


def test_light_aircraft_circuits_give_several_approaches():
    # F-HMAC flew circuits at Étampes (LFOX) that afternoon: go-arounds and a last approach
    (tr,) = read_tracks(OPENSKY / "FHMAC_20211007.csv")
    segs = find_approaches(clean(tr), RunwayDatabase.bundled())
    lfox = [s for s in segs if s.runway.airport == "LFOX"]
    assert len(lfox) >= 3
    assert "go-around" in {s.outcome for s in lfox}
    assert all(a.stop < b.start for a, b in zip(segs, segs[1:]))


def test_two_landings_in_one_export_are_judged_separately():
    (a,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    (b,) = read_tracks(OPENSKY / "EJU186H_20211007.csv")
    later = b.data.copy()
    later[S.TIME] += a.t[-1] - b.t[0] + 3600.0
    later[S.LINE] += int(a.data[S.LINE].max())
    both = a.with_data(pd.concat([a.data, later], ignore_index=True))
    result = check_trace(both, CheckOptions(spec=load_spec("paper"), aircraft=profile("A320")))
    assert [x.runway.name for x in result.approaches] == ["LFPO/06", "LFPO/06"]
    assert [x.index for x in result.approaches] == [1, 2]
    assert result.approaches[0].window.t_end < result.approaches[1].window.t_start


def test_runway_override_that_the_track_never_approaches():
    (tr,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    with pytest.raises(NoApproachError, match="approaches no runway"):
        find_approaches(clean(tr), runway=RunwayDatabase.bundled().get("LFPG/26L"))
