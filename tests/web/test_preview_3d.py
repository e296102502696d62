"""The 3D geometry preview in a real browser: a 3D case with a mesh solid attached from a file,
drawn with WebGL (three.js) from POST /cases/scene."""

from __future__ import annotations

import io
import json
import shutil

import numpy as np
import pytest
from matplotlib import image
from playwright.sync_api import sync_playwright

from tests.service.helpers import mesh_case, stl_box
from tests.web.conftest import SCREENSHOTS, screenshot


@pytest.fixture(scope="module")
def browser():
    """Chromium with WebGL in software (SwiftShader): headless machines have no GPU, and newer
    Chromium no longer falls back to SwiftShader unless told to."""
    exe = shutil.which("chromium")
    if exe is None:
        pytest.fail("Debian's chromium is not installed (scripts/system_deps.sh installs it)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=[
            "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader"])
        yield b
        b.close()


def _colours(png: bytes) -> np.ndarray:
    img = image.imread(io.BytesIO(png), format="png")[..., :3]
    return np.unique((img * 255).round().astype(np.uint8).reshape(-1, 3), axis=0)


def test_a_3d_case_with_a_mesh_from_a_file_is_drawn_in_3d(page, tmp_path):
    case = mesh_case()
    block = case["geometry"]["solids"].pop()               # enter the case without its mesh
    page.fill("#case-text", json.dumps(case, indent=2))
    page.wait_for_selector('#preview3d[data-state="ready"][data-shapes="2"]')
    assert page.is_hidden("#preview") and page.is_visible("#preview3d canvas")
    assert page.get_attribute("#preview3d", "data-triangles") == str(12 + 5 * 12)
    # Attach the block's STL (millimetres) as a new solid with the form's file input.
    stl = tmp_path / "block.stl"
    stl.write_bytes(stl_box([300, 150, 0], [380, 250, 80]))
    assert page.is_visible("#mesh-row")
    page.select_option("#mesh-units", "mm")
    page.set_input_files("#mesh-file", str(stl))
    page.wait_for_selector('#preview3d[data-state="ready"][data-shapes="3"]')
    assert page.get_attribute("#preview3d", "data-triangles") == str(12 + 5 * 12 + 12)
    text = page.input_value("#case-text")
    assert "type: mesh" in text and "units: mm" in text and "format: stl" in text
    assert block["data"][:40] in text                    # the same bytes the test's case holds
    assert page.locator("#mesh-target option").count() == 2     # "a new solid" and solids[1]
    page.wait_for_selector("#submit-button:not([disabled])")   # the case checks out too
    # The canvas shows the scene: many colours (shaded walls, translucent fluid over them,
    # the red probe), among them the fluid's blue over the background.
    canvas = page.locator("#preview3d canvas")
    box = canvas.bounding_box()
    assert box["width"] > 300 and box["height"] > 300
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    png = canvas.screenshot(path=str(SCREENSHOTS / "preview-3d-canvas.png"))
    colours = _colours(png)
    assert len(colours) > 50, len(colours)
    blueish = (colours[:, 2].astype(int) - colours[:, 0] > 60)
    reddish = (colours[:, 0].astype(int) - colours[:, 1] > 100) & (colours[:, 0] > 150)
    assert blueish.any() and reddish.any()
    # Rotating with the mouse changes the picture (the screenshot scrolled the canvas).
    canvas.scroll_into_view_if_needed()
    box = canvas.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] / 2 + 120, box["y"] + box["height"] / 2 + 40, steps=8)
    page.mouse.up()
    assert canvas.screenshot() != png
    screenshot(page, "preview-3d")


def test_a_2d_case_keeps_the_side_view_and_a_bad_3d_case_says_why(page):
    page.select_option("#preset-select", "dam_break_2d")
    page.wait_for_function("document.querySelector('#case-text').value.includes('dam_break_2d')")
    assert page.is_visible("#preview") and page.is_hidden("#preview3d")
    assert page.is_hidden("#mesh-row")
    case = mesh_case()
    case["geometry"]["solids"][1]["data"] = "bm90IGEgbWVzaA=="
    page.fill("#case-text", json.dumps(case))
    page.wait_for_function("document.querySelector('#preview-note').textContent"
                           ".includes('cannot be drawn yet')")
    assert "solids[1].data" in page.inner_text("#preview-note")
