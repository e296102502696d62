"""The web page in a real browser against the real server and worker (Playwright + Chromium)."""

from __future__ import annotations

import time

import h5py
import pytest

from tests.service.helpers import A, small_job, wait_status
from tests.web.conftest import screenshot


def _points(pg, probe: str) -> int:
    return int(pg.get_attribute(f'.plot[data-probe="{probe}"]', "data-points") or 0)


def test_submit_a_preset_watch_it_run_and_download_the_hdf5(page, tmp_path, web_service):
    page.select_option("#preset-select", "dam_break_2d")
    page.wait_for_function("document.querySelector('#case-text').value.includes('dam_break_2d')")
    page.fill('[data-path="resolution.dp"]', str(A / 10))
    page.fill('[data-path="time.end"]', "0.6")
    page.fill("#tags-input", "web-test, coarse")
    page.wait_for_selector("#submit-button:not([disabled])")
    assert "particles" in page.inner_text('[data-testid="check-summary"]')
    estimate = page.inner_text('[data-testid="estimate-summary"]')
    assert "Estimated run" in estimate and "on a CPU worker" in estimate
    assert "dp: 0.005715" in page.input_value("#case-text")    # the editor follows the form
    screenshot(page, "submit")
    page.click("#submit-button")
    page.wait_for_url("**/#/job/*")
    page.wait_for_selector('[data-testid="job-status"].running', timeout=60_000)
    # The pressure plot gains points while the job runs.
    page.wait_for_function("Number(document.querySelector('.plot[data-probe=\"p_back_wall\"]')"
                           "?.dataset.points) > 3", timeout=60_000)
    # The live plots span 0 to the end time from the start.
    plot = page.locator('.plot[data-probe="p_back_wall"]')
    assert (plot.get_attribute("data-xmin"), plot.get_attribute("data-xmax")) == ("0", "0.6")
    params = page.inner_text('[data-testid="job-params"]')
    assert "dp=0.005715" in params and "end=0.6" in params and "web-test" in params
    first = _points(page, "p_back_wall")
    deadline = time.monotonic() + 60
    while _points(page, "p_back_wall") <= first and time.monotonic() < deadline:
        page.wait_for_timeout(100)
    assert _points(page, "p_back_wall") > first
    assert page.get_attribute('[data-testid="job-status"]', "class").endswith("running")
    screenshot(page, "job-running")
    page.wait_for_selector('[data-testid="job-status"].succeeded', timeout=180_000)
    with page.expect_download() as info:
        page.click('[data-file="result.h5"]')
    path = tmp_path / "result.h5"
    info.value.save_as(path)
    with h5py.File(path) as f:
        assert f.attrs["verdict"] == "completed"
        assert len(f["probes/p_back_wall/value"]) == _points(page, "p_back_wall")
    # The y axis is labelled with the probe's quantity and units (uPlot draws it on canvas).
    assert page.get_attribute('.plot[data-probe="p_back_wall"]', "data-units") == "wall pressure [Pa]"
    assert page.get_attribute('.plot[data-probe="h_column"]', "data-units") == "water level [m]"
    # The particle snapshot has axes in metres; Play steps through the frames to the last.
    page.wait_for_function("document.querySelector('#snapshot').dataset.axes")
    assert page.get_attribute("#snapshot", "data-axes").startswith("x [m]|z [m]|")
    page.eval_on_selector("#frame-slider", "s => { s.value = s.max - 8; s.dispatchEvent(new Event('input')); }")
    page.click("#frame-play")        # plays on from the slider's frame
    assert page.get_attribute("#frame-play", "data-playing") == "yes"
    page.wait_for_selector('#frame-play[data-playing="no"]', timeout=30_000)
    assert page.input_value("#frame-slider") == page.get_attribute("#frame-slider", "max")
    screenshot(page, "job-finished")
    # Extend it from the page: the continuation opens, linked to its parent, and its plots
    # carry on from the parent's samples.
    parent_url, parent_points = page.url, _points(page, "kinetic_energy")
    page.fill("#extend-end", "0.7")
    page.click('[data-action="extend"]')
    page.wait_for_function(f"location.href !== {parent_url!r}")
    page.wait_for_selector('[data-testid="job-status"].succeeded', timeout=180_000)
    assert parent_url.endswith(page.get_attribute('[data-testid="parent-link"]', "href"))
    assert "extend of" in page.inner_text('[data-testid="job-params"]')
    page.wait_for_function("Number(document.querySelector('.plot[data-probe=\"kinetic_energy\"]')"
                           f"?.dataset.points) > {parent_points}")
    assert page.get_attribute('.plot[data-probe="kinetic_energy"]', "data-xmax") == "0.7"
    # The list shows the parameters that differ from the preset, and filters by tag (the
    # extension keeps its parent's tags).
    page.goto(page.url.split("#")[0] + "#/jobs")
    page.fill("#jobs-tag", "web-test")
    rows = page.locator('[data-testid="jobs-table"] tbody tr')
    page.wait_for_function("document.querySelectorAll('#jobs-body tr').length === 2")
    assert "end=0.7" in rows.nth(0).inner_text() and "end=0.6" in rows.nth(1).inner_text()
    assert all("dp=0.005715" in t for t in rows.all_inner_texts())


def test_an_invalid_dp_shows_at_its_field_and_nothing_is_queued(page, web_service):
    with web_service.client() as c:
        before = c.get("/jobs").json()["count"]
    page.fill('[data-path="resolution.dp"]', "-1")
    error = page.wait_for_selector('[data-testid="error-resolution.dp"]')
    assert "greater than 0" in error.inner_text()
    assert page.is_disabled("#submit-button")
    page.dispatch_event("#case-form", "submit")       # even a forced submit is refused
    page.wait_for_selector("#banner:not([hidden])")
    page.fill('[data-path="resolution.dp"]', "abc")
    page.wait_for_selector('[data-testid="error-resolution.dp"]')
    with web_service.client() as c:
        assert c.get("/jobs").json()["count"] == before


def _finished_sloshing_jobs(svc, n=2):
    # The preset's wall sensor sits at the still-water line, where a coarse tank that has barely
    # begun to roll is partly dry (samples missing); here it is 6 cm lower on the same wall.
    body = {"preset": "spheric_test10_sloshing", "backend": "cpu", "overrides": {
        "resolution": {"dp": 0.01}, "time": {"end": 0.3, "probe_interval": 0.005,
                                             "output_interval": 0.1},
        "probes": [{"type": "wall_pressure", "name": "sensor1", "position": [-0.45, 0.03]},
                   {"type": "pressure", "name": "dry", "position": [0.0, 0.45]}]}}
    with svc.client() as c:
        ids = [c.post("/jobs", json=body).json()["id"] for _ in range(n)]
        for job_id in ids:
            assert wait_status(c, job_id, {"succeeded", "failed"}, 300)["status"] == "succeeded"
    return ids


def _compare(page, probe, reference=""):
    page.select_option("#compare-reference", reference)
    page.wait_for_selector(f'#compare-probe option[value="{probe}"]', state="attached")
    page.select_option("#compare-probe", probe)
    page.click("#compare-button")


def test_compare_two_jobs_with_a_reference_dataset(page, web_service):
    ids = _finished_sloshing_jobs(web_service)
    page.goto(web_service.url + "/#/compare")
    for job_id in ids:
        page.check(f'#compare-jobs input[value="{job_id}"]')
    assert "dp=0.01" in page.inner_text('[data-testid="compare-jobs"]')
    _compare(page, "sensor1", "spheric_test10")
    rows = page.locator('[data-testid="compare-table"] tbody tr')
    rows.nth(2).wait_for()
    assert rows.count() == 3
    assert "spheric_test10:sensor1" in rows.nth(0).inner_text()
    assert "base" in rows.nth(0).inner_text()
    heads = page.locator('[data-testid="compare-table"] thead th').all_inner_texts()
    assert heads[2:] == ["Peak [Pa]", "Peak time [s]", "RMS diff. [Pa]", "Peak diff. [Pa]",
                         "Peak-time diff. [s]"]
    for k in (1, 2):   # each job: an RMS difference in Pa against the experiment, legend dp
        cells = rows.nth(k).locator("td").all_inner_texts()
        assert float(cells[4].replace(",", "")) > 0 and "dp=0.01" in cells[0]
        assert all(c.strip() not in ("0", "-0") for c in cells[2:])   # significant digits
    width = page.evaluate("document.querySelector('#compare-plot canvas').getBoundingClientRect().width")
    assert width > 900           # the plot fills its full-width card
    screenshot(page, "compare")
    # Without a reference the base is the first job checked, not the newest.
    page.uncheck(f'#compare-jobs input[value="{ids[0]}"]')
    page.check(f'#compare-jobs input[value="{ids[0]}"]')
    _compare(page, "sensor1")
    page.wait_for_function(f"document.querySelector('#compare-base').textContent.includes('{ids[1][:8]}')")
    assert "base" in rows.nth(0).inner_text() and ids[1][:8] in rows.nth(0).inner_text()
    # A probe without samples: nothing plotted, and the page says why.
    _compare(page, "dry")
    note = page.wait_for_selector('[data-testid="compare-note"]:not([hidden])')
    assert "no samples" in note.inner_text()
    assert page.locator("#compare-plot canvas").count() == 0
    # An error clears the previous table and plot.
    _compare(page, "sensor1", "spheric_test2")
    page.wait_for_selector("#banner:not([hidden])")
    assert rows.count() == 0 and page.locator("#compare-plot canvas").count() == 0


def test_cancel_a_running_job_from_the_list(page, web_service):
    with web_service.client() as c:
        job = c.post("/jobs", json=small_job(t_end=5.0)).json()
        wait_status(c, job["id"], {"running"}, 120)
    page.goto(web_service.url + "/#/jobs")
    row = page.locator(f'tr[data-job="{job["id"]}"]')
    row.locator('[data-action="cancel"]').click()
    page.wait_for_selector(f'tr[data-job="{job["id"]}"][data-status="cancelled"]', timeout=30_000)
    screenshot(page, "jobs")


@pytest.mark.parametrize("width", [420])
def test_a_narrow_window_shows_the_form_without_horizontal_scrolling(page, width):
    page.set_viewport_size({"width": width, "height": 900})
    page.goto(page.url.split("#")[0] + "#/submit")
    page.wait_for_selector('[data-path="resolution.dp"]')
    overflow = page.evaluate("document.documentElement.scrollWidth - window.innerWidth")
    assert overflow <= 0
    screenshot(page, "submit-narrow")


def test_tokens_are_created_shown_once_and_revoked_on_the_page(page, web_service):
    page.goto(web_service.url + "/#/tokens")
    page.wait_for_function("document.querySelector('[data-testid=\"me-summary\"]').textContent"
                           ".includes('alice')")
    page.fill("#token-label", "notebook")
    page.click("#token-create button")
    token = page.wait_for_selector('[data-testid="token-value"]').inner_text()
    with web_service.client(token) as c:
        assert c.get("/me").json()["name"] == "alice"
    row = page.locator('#tokens-body tr', has_text="notebook")
    row.locator('[data-action="revoke"]').click()
    page.wait_for_function("[...document.querySelectorAll('#tokens-body tr')].some(r => "
                           "r.textContent.includes('notebook') && r.textContent.includes('revoked'))")
    with web_service.client(token) as c:
        assert c.get("/me").status_code == 401
    screenshot(page, "tokens")


def test_the_api_docs_render_with_the_internet_out_of_reach(browser, web_service):
    context = browser.new_context()
    outside = []

    def only_local(route):
        if route.request.url.startswith(web_service.url):
            return route.continue_()
        outside.append(route.request.url)
        return route.abort()
    context.route("**/*", only_local)
    pg = context.new_page()
    pg.goto(web_service.url + "/docs")
    pg.wait_for_selector(".swagger-ui .info .title", timeout=30_000)
    assert "SPH simulation service" in pg.inner_text(".swagger-ui .info .title")
    pg.wait_for_selector('.opblock-summary-path[data-path="/api/v1/jobs/{job_id}/extend"]')
    assert outside == []
    screenshot(pg, "api-docs")
    context.close()
