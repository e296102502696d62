"""The Studies view in a real browser against the real server and worker: a study built in the
form (preset, overrides, fields to vary, metric), its live table and plot, refusals named at
their fields, a reference series uploaded as CSV, deletion."""

from __future__ import annotations

from tests.web.conftest import screenshot

# The dam break's column width A = 0.05715 m: dp = A/6 and A/8, a tenth of a second each
# (seconds per member on one thread).
DPS = "0.009525, 0.00714375"
SHORT = "time: {end: 0.1, probe_interval: 0.004, output_interval: 0.02}"


def _open_form(page, web_service, preset="dam_break_2d"):
    page.goto(web_service.url + "/#/studies")
    page.wait_for_selector(f'#study-base option[value="{preset}"]', state="attached")
    page.select_option("#study-base", preset)
    page.fill("#study-overrides", SHORT)
    page.wait_for_selector('#study-paths option[value="resolution.dp"]', state="attached")
    # Fields the preset leaves at their defaults are offered too (from POST /studies/fields).
    page.wait_for_selector('#study-paths option[value="physics.shifting.coefficient"]',
                           state="attached")


def _row(page, n):
    return page.locator("#study-fields .sweep-field").nth(n)


def _members(page) -> str:
    return page.inner_text('[data-testid="study-count"]')


def _studies(web_service) -> list[dict]:
    with web_service.client() as c:
        return c.get("/studies", params={"limit": 100}).json()["data"]


def test_a_study_from_the_form_runs_with_a_live_table_and_its_plot(page, web_service):
    _open_form(page, web_service)
    page.fill("#study-name", "dam break dp")
    assert page.input_value("#study-metric") == "dam_break_front"     # the preset's metric
    assert _row(page, 0).locator(".path").input_value() == "resolution.dp"
    _row(page, 0).locator(".values").fill(DPS)
    page.wait_for_function("document.querySelector('[data-testid=\"study-count\"]').dataset.members === '2'")
    assert _members(page) == "2 members"
    # Another field multiplies the members (product) or pairs them (zip); removing it undoes it.
    page.click("#study-add-field")
    _row(page, 1).locator(".path").fill("physics.boundary")
    _row(page, 1).locator(".values").fill("dbc, mdbc, dbc")
    assert _members(page) == "6 members"
    page.select_option("#study-mode", "zip")
    assert "zip needs as many values" in _members(page)
    page.select_option("#study-mode", "product")
    _row(page, 1).locator('[data-action="remove-field"]').click()
    assert _members(page) == "2 members"
    # A probe metric offers the base case's probes.
    page.select_option("#study-metric", "convergence")
    probes = page.locator("#study-probe option").evaluate_all("os => os.map(o => o.value)")
    assert {"front", "p_back_wall", "h_column"} <= set(probes)
    page.select_option("#study-metric", "dam_break_front")
    assert page.is_hidden("#study-probe")
    screenshot(page, "study-form")

    page.click("#study-submit")
    page.wait_for_url("**/#/study/*")
    study_id = page.url.rsplit("/", 1)[1]
    page.wait_for_selector('[data-testid="study-status"].completed', timeout=120_000)
    rows = page.locator("#study-rows tr")
    assert rows.count() == 2
    assert page.locator('#study-rows tr[data-status="succeeded"]').count() == 2
    heads = page.locator("#study-head th").all_inner_texts()
    assert heads[:3] == ["#", "resolution.dp", "Status"]
    assert "surge front, mean |error| [-]" in heads and "Run time [s]" in heads
    for k, dp in enumerate(["0.009525", "0.00714375"]):
        cells = rows.nth(k).locator("td")
        assert cells.nth(1).inner_text() == dp
        error = rows.nth(k).locator('td[data-column="front_mean"]').inner_text()
        assert 0 < float(error) < 1
    assert "2 succeeded" in page.inner_text('[data-testid="study-counts"]')
    assert page.locator("#study-rows td.pareto", has_text="★").count() >= 1
    # The plot, fetched with the token, is shown once the members have finished.
    page.wait_for_function("(() => { const i = document.querySelector('#study-plot');"
                           " return !i.hidden && i.complete && i.naturalWidth > 0; })()")
    assert page.evaluate("document.querySelector('#study-plot').naturalWidth") > 300
    screenshot(page, "study")
    # What the form sent: numbers as numbers, the overrides merged into the preset.
    with web_service.client() as c:
        study = c.get(f"/studies/{study_id}").json()
    assert study["spec"]["sweep"]["fields"] == {"resolution.dp": [0.009525, 0.00714375]}
    assert study["spec"]["base"] == {"preset": "dam_break_2d", "case": None, "overrides": {
        "time": {"end": 0.1, "probe_interval": 0.004, "output_interval": 0.02}}}
    # A row links to its member's job; the list shows the study.
    job_id = rows.nth(0).get_attribute("data-job")
    rows.nth(0).locator("a").click()
    page.wait_for_url(f"**/#/job/{job_id}")
    page.wait_for_selector('[data-testid="job-status"].succeeded')
    page.click('nav [data-nav="studies"]')
    listed = page.locator(f'#studies-body tr[data-study="{study_id}"]')
    listed.wait_for()
    assert "completed" in listed.inner_text() and "2 of 2 done" in listed.inner_text()


def test_refusals_are_shown_at_their_fields_and_nothing_is_queued(page, web_service):
    before = len(_studies(web_service))
    _open_form(page, web_service)
    _row(page, 0).locator(".path").fill("resolution.dpp")
    _row(page, 0).locator(".values").fill("0.01")
    page.click("#study-submit")
    item = page.wait_for_selector('#study-errors li[data-field="sweep.fields.resolution.dpp"]')
    assert "is not a field of the base case" in item.inner_text()
    beside = _row(page, 0).locator('[data-testid="study-error-sweep.fields.resolution.dpp"]')
    assert "is not a field" in beside.inner_text()
    assert "invalid" in _row(page, 0).locator(".path").get_attribute("class")
    screenshot(page, "study-refused")
    # A member's own case error is named by member and shown at the field that made it.
    _row(page, 0).locator(".path").fill("resolution.dp")
    _row(page, 0).locator(".values").fill("0.01, -0.01")
    page.click("#study-submit")
    page.wait_for_selector('#study-errors li[data-field="members[1].resolution.dp"]')
    assert "greater than 0" in _row(page, 0).locator(".field-error").inner_text()
    # A probe metric without its reference series: the API names the missing input.
    page.select_option("#study-metric", "probe_reference")
    _row(page, 0).locator(".values").fill("0.009525")
    page.click("#study-submit")
    page.wait_for_selector('#study-errors li[data-field="metric.probe_reference.reference"]')
    assert "required" in page.inner_text('[data-opt="reference"] .field-error')
    assert len(_studies(web_service)) == before
    assert not page.url.split("#")[1].startswith("/study/")
    # The case in the New case editor can be the base: its probes are offered.
    page.select_option("#study-base", "@editor")
    page.wait_for_selector('#study-probe option[value="p_wall"]', state="attached")
    assert "my_case" in page.inner_text('#study-base option[value="@editor"]')


def test_a_reference_series_uploaded_as_csv_goes_with_the_study_which_is_deleted(
        page, web_service, tmp_path):
    csv = tmp_path / "front.csv"
    csv.write_text("time,value\n0.0,0.05715\n0.05,0.08\n0.1,0.12\n")
    _open_form(page, web_service)
    page.fill("#study-name", "front against a csv")
    page.select_option("#study-metric", "probe_reference")
    page.select_option("#study-probe", "front")
    page.set_input_files("#study-reference", str(csv))
    note = page.wait_for_selector('[data-testid="study-reference-note"]:not([hidden])')
    assert "3 samples" in note.inner_text()
    _row(page, 0).locator(".values").fill("0.009525")
    page.fill("#study-span-0", "0.02")
    page.fill("#study-span-1", "0.1")
    assert _members(page) == "1 member"
    page.click("#study-submit")
    page.wait_for_url("**/#/study/*")
    study_id = page.url.rsplit("/", 1)[1]
    page.wait_for_selector('[data-testid="study-status"].completed', timeout=120_000)
    with web_service.client() as c:
        metric = c.get(f"/studies/{study_id}").json()["spec"]["metric"]
    assert metric["probe"] == "front" and metric["span"] == [0.02, 0.1]
    assert metric["reference"] == {"time": [0.0, 0.05, 0.1], "value": [0.05715, 0.08, 0.12]}
    assert page.locator('#study-head th[data-column="rms"]').count() == 1
    float(page.inner_text('#study-rows td[data-column="rms"]'))
    # Deleting asks first, then removes the study with its members.
    page.once("dialog", lambda d: d.accept())
    page.click('[data-action="delete-study"]')
    page.wait_for_url("**/#/studies")
    with web_service.client() as c:
        assert c.get(f"/studies/{study_id}").status_code == 404
    assert page.locator(f'#studies-body tr[data-study="{study_id}"]').count() == 0
