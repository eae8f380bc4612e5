""":mod:`tsa_topp.analysis.report.sequence`: the reference sequence file and its errors."""
from __future__ import annotations

import pytest

from tsa_topp import InvalidParameterError
from tsa_topp.analysis.report.sequence import load_sequence_mm, reference_sequence

def test_reference_sequence_file():
    seq = load_sequence_mm()
    strokes = [abs(b - a) for a, b in seq]
    assert seq[strokes.index(max(strokes))] == (5.0, 30.0) and strokes.count(max(strokes)) == 1
    assert all(5.0 <= x <= 30.0 for pair in seq for x in pair)
    assert any(b > a for a, b in seq) and any(b < a for a, b in seq)
    assert len({x for pair in seq for x in pair}) >= 4
    assert (5.0, 30.0) in load_sequence_mm(quick=True)
    trs = reference_sequence(quick=True)
    assert trs[0].start == pytest.approx(5e-3) and trs[0].goal == pytest.approx(30e-3)


def test_sequence_file_errors(tmp_path):
    broken = tmp_path / "seq.toml"
    broken.write_text("[[transition]]\nfrom_mm = 5.0\nto_mm = 30.0\n[[transition]]\nfrom_mm = 20.0\nto_mm = 5.0\n")
    with pytest.raises(InvalidParameterError, match="starts at 20 mm but move 1 ended at 30 mm"):
        load_sequence_mm(broken)
    broken.write_text("[[transition]]\nfrom_mm = 5.0\nto_mm = 'far'\n")
    with pytest.raises(InvalidParameterError, match="to_mm"):
        load_sequence_mm(broken)
