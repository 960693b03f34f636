"""Preset loading and validation."""

import math
from pathlib import Path

import numpy as np
import pytest

from mfi.errors import MfiInputError
from mfi.morphology import load_preset, preset_names

REF = Path(__file__).resolve().parents[1] / "src" / "mfi" / "presets" / "mfi.toml"


def test_reference_preset_matches_model_md():
    p = load_preset("mfi")
    assert p.body.mass == 1.0e-4 and p.wing.length == 11.0e-3
    assert p.wing.mean_chord == 3.0e-3 and p.wing.rotation_axis_chord_fraction == 0.25
    assert p.wing.hinge == (0.0, 1.0e-3, 1.0e-3)
    assert p.wing.stroke_amplitude == pytest.approx(math.pi / 3, abs=1e-15)
    a, b, c = 5e-3, 2e-3, 2e-3
    np.testing.assert_allclose(p.body.inertia, 1e-4 / 5 * np.array([b * b + c * c, a * a + c * c,
                                                                    a * a + b * b]))
    assert p.wing.max_chord == pytest.approx(4 * 3e-3 / math.pi)
    assert all(p.sources[k] for k in p.sources)
    assert "mfi" in preset_names()


def test_copied_and_edited_preset_loads_from_path(tmp_path):
    text = REF.read_text().replace("value = 1.0e-4", "value = 1.2e-4")
    f = tmp_path / "heavy.toml"
    f.write_text(text)
    assert load_preset(str(f)).body.mass == 1.2e-4


@pytest.mark.parametrize("old,new,needle", [
    ("mass = { value = 1.0e-4", "mass = { value = -1.0e-4", "body.mass must be positive"),
    ("mass = { value = 1.0e-4", "mass = { value = nan", "body.mass must be finite"),
    ("length = { value = 11.0e-3", "length = { value = \"long\"", "wing.length must be a number"),
    ("unit = \"kg\"", "unit = \"g\"", "body.mass has unit 'g'"),
    ("[environment]", "[environment]\nwind = { value = 1.0, unit = \"m/s\" }", "unknown key"),
    ("semi_axes = { value = [5.0e-3, 2.0e-3, 2.0e-3]", "semi_axes = { value = [5.0e-3, 2.0e-3]",
     "list of 3 numbers"),
    ("semi_axes = { value = [5.0e-3, 2.0e-3, 2.0e-3]", "semi_axes = { value = [5.0e-3, 0.0, 2e-3]",
     "body.semi_axes must be positive"),
])
def test_bad_preset_gives_one_line_error_naming_field_and_file(tmp_path, old, new, needle):
    f = tmp_path / "bad.toml"
    assert old in REF.read_text()
    f.write_text(REF.read_text().replace(old, new, 1))
    with pytest.raises(MfiInputError) as e:
        load_preset(str(f))
    msg = str(e.value)
    assert needle in msg and str(f) in msg and "\n" not in msg


def test_missing_field_is_reported(tmp_path):
    lines = [ln for ln in REF.read_text().splitlines() if not ln.startswith("mean_chord")]
    f = tmp_path / "missing.toml"
    f.write_text("\n".join(lines))
    with pytest.raises(MfiInputError, match="missing field wing.mean_chord"):
        load_preset(str(f))
