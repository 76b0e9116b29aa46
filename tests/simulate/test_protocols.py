import pytest

from telegait.protocols import ProtocolError, load_protocol


def test_sagittal_12_has_six_markers_per_side_in_order():
    p = load_protocol("sagittal-12")
    parts = ["SHO", "HIP", "KNEE", "ANKLE", "HEEL", "TOE"]
    assert p.marker_names == tuple(f"{s}_{m}" for s in "RL" for m in parts)


def test_cluster_modes_follow_paper_sec_3c():
    p = load_protocol("sagittal-12")
    modes = {m.name.split("_")[1]: m.cluster_mode for m in p.markers}
    assert modes == {
        "SHO": "top",
        "HIP": "bottom",
        "KNEE": "normal",
        "ANKLE": "normal",
        "HEEL": "top",
        "TOE": "top",
    }


def test_unknown_protocol_is_named_in_the_error():
    with pytest.raises(ProtocolError, match="no-such"):
        load_protocol("no-such")
