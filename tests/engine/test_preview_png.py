"""``sph check CASE --preview out.png``: a picture of the particles, coloured by wall layer."""

from __future__ import annotations

import dataclasses
import json
import struct

import numpy as np
import pytest
from matplotlib import image
from matplotlib.colors import to_rgb

from engine.case import case_from_dict, load_case
from engine.cli import main
from engine.geometry import build_particles
from engine.presets import preset_dict
from engine.preview import FLUID_COLOUR, write_preview
from tests.service.helpers import mesh_case

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _png_size(path) -> tuple[int, int]:
    raw = path.read_bytes()
    assert raw[:8] == PNG_SIGNATURE and raw[12:16] == b"IHDR"
    return struct.unpack(">II", raw[16:24])


def _pixels_like(img, rgb, tol=0.04) -> int:
    return int(np.count_nonzero(np.all(np.abs(img[..., :3] - rgb) < tol, axis=-1)))


def _check(args, capsys) -> str:
    assert main(["check", *args]) == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("dim", [2, 3])
def test_check_preview_draws_fluid_and_every_wall_layer(tmp_path, capsys, dim):
    if dim == 2:
        spec, layers = "dam_break_2d", 4
    else:
        spec, layers = tmp_path / "mesh.json", 4
        spec.write_text(json.dumps(mesh_case()))
    out = tmp_path / "pictures" / f"preview{dim}.png"
    printed = _check([str(spec), "--preview", str(out)], capsys)
    assert f"preview: {out}" in printed and f"in {layers} layers" in printed
    width, height = _png_size(out)
    assert (width, height) == ((1210, 715) if dim == 2 else (1650, 715))
    img = image.imread(out)
    assert img.shape[:2] == (height, width)
    # The fluid's colour and the first and last wall layers' colours (autumn colour map from
    # red, layer 0, to yellow) each cover a visible part of the picture.
    assert _pixels_like(img, to_rgb(FLUID_COLOUR)) > 2000
    assert _pixels_like(img, (1.0, 0.0, 0.0)) > 1000                     # layer 0
    assert _pixels_like(img, (1.0, 0.85, 0.0), tol=0.05) > 500            # layer 3
    # mDBC: the normals of the first layer are drawn as black arrows (text is black too, so
    # compare with the same particles drawn without normals).
    case = load_case(spec) if dim == 3 else case_from_dict(preset_dict(spec))
    pset = build_particles(case)
    assert pset.normal is not None
    bare = write_preview(case, dataclasses.replace(pset, normal=None), tmp_path / "bare.png")
    black = [_pixels_like(image.imread(f), (0.0, 0.0, 0.0), tol=0.1) for f in (out, bare)]
    assert black[0] > black[1] + (100 if dim == 2 else 500), black


def test_the_picture_follows_the_case(tmp_path, capsys):
    """Half the water: fewer fluid-coloured pixels; no picture for a case that is refused."""
    case = mesh_case()
    counts = []
    for top in (0.16, 0.08):
        case["geometry"]["fluid"][0]["max"][2] = top
        spec, out = tmp_path / f"c{top}.json", tmp_path / f"c{top}.png"
        spec.write_text(json.dumps(case))
        _check([str(spec), "--preview", str(out)], capsys)
        counts.append(_pixels_like(image.imread(out), to_rgb(FLUID_COLOUR)))
    assert counts[1] < 0.8 * counts[0], counts
    case["resolution"]["dp"] = -1
    spec, out = tmp_path / "bad.json", tmp_path / "bad.png"
    spec.write_text(json.dumps(case))
    assert main(["check", str(spec), "--preview", str(out)]) == 2
    assert not out.exists()
