"""The clinician dashboard in a real headless Chromium against the real service (issue #7)."""

from __future__ import annotations

import datetime as dt
import re
import uuid

import httpx

from tests.frontend.conftest import api_login, axe_check


def login(page, dashboard) -> None:
    page.goto("/")
    page.get_by_label("E-mail").fill(dashboard["email"])
    page.get_by_label("Password").fill(dashboard["password"])
    page.get_by_role("button", name="Log in").click()
    page.get_by_role("heading", name="Caseload").wait_for()


def test_clinician_journey(page, dashboard, shots):
    """Log in, find a patient, progress page, report, viewer, pairing, failed reason; axe on
    every page and a screenshot of each."""
    violations = []
    page.goto("/")
    page.get_by_label("E-mail").wait_for()
    violations += axe_check(page, "login")
    page.screenshot(path=shots / "01-login.png")
    login(page, dashboard)

    rows = page.get_by_test_id("patient-row")
    rows.first.wait_for()
    page.wait_for_function("!document.body.innerText.includes('checking')", timeout=20_000)
    assert rows.count() == 12  # the other clinic's patient is not listed
    assert "Other Clinic Patient" not in page.content()
    # sorted by who needs attention: the first rows carry flags
    first_flags = rows.first.locator(".flag")
    assert first_flags.count() >= 1
    assert page.locator(".flag-failed").count() >= 1
    assert page.locator(".flag-decline").count() >= 1
    assert page.locator(".flag-adherence").count() >= 1
    violations += axe_check(page, "caseload")
    page.screenshot(path=shots / "02-caseload.png", full_page=True)

    # search
    target = next(p for p in dashboard["patients"] if p["fails_last"])
    page.get_by_label("Search patients").fill(target["ref"])
    page.wait_for_function("document.querySelectorAll('[data-testid=patient-row]').length === 1")
    page.get_by_role("link", name=target["name"]).click()

    # patient page: progress charts with the stroke classes, failed session's reason
    page.get_by_role("heading", name=target["name"]).wait_for()
    page.wait_for_selector("figure[aria-label='Walking speed'] .main-svg", timeout=20_000)
    assert page.locator("figure[aria-label='Walking speed']").inner_text().count("Household") >= 1
    failed = page.locator("[data-testid=session-row][data-state=failed]")
    failed.first.wait_for()
    assert "fewer than 6 of 12 markers" in failed.first.inner_text()
    page.wait_for_selector("figure[aria-label='Knee range of motion'] .main-svg")
    violations += axe_check(page, "patient")
    page.screenshot(path=shots / "03-patient.png", full_page=True)

    # pair a device, then revoke it
    page.get_by_role("button", name="Create pairing code").click()
    code = page.get_by_test_id("pairing-code").inner_text()
    assert re.fullmatch(r"\w{5}-\w+", code), code
    r = httpx.post(f"{dashboard['base_url']}/api/v1/pairing/exchange",
                   json={"code": code, "device_name": "hallway"})  # fmt: skip
    assert r.status_code == 201, r.text
    page.reload()
    page.get_by_role("button", name="Revoke hallway").click()
    page.get_by_role("button", name="Confirm revoke").click()
    page.locator("[data-testid=device]", has_text="hallway").get_by_text("revoked").wait_for()
    page.screenshot(path=shots / "04-devices.png")

    # report: curves against the normative band, table, exports
    page.get_by_role("link", name="Open report").first.click()
    page.get_by_role("heading", name="Session report").wait_for()
    for angle in ("Hip flexion", "Knee flexion", "Ankle dorsiflexion"):
        page.wait_for_selector(f"figure[aria-label='{angle} over the gait cycle'] .main-svg")
    assert "Perry" in page.inner_text("main")
    table = page.get_by_role("region", name="Spatiotemporal parameters")
    assert "Step length (mm)" in table.inner_text()
    with page.expect_download() as dl:
        page.get_by_role("button", name="Export CSV").click()
    assert dl.value.suggested_filename.endswith(".csv")
    violations += axe_check(page, "report")
    page.screenshot(path=shots / "05-report.png", full_page=True)
    page.emulate_media(media="print")
    page.screenshot(path=shots / "05b-report-print.png", full_page=True)
    assert not page.get_by_role("button", name="Export CSV").is_visible()
    page.emulate_media(media="screen")

    # viewer: play, step, jump to an event
    page.get_by_role("link", name="Open viewer").click()
    page.get_by_test_id("viewer-canvas").wait_for()
    label = page.get_by_test_id("frame-label")
    assert label.inner_text().startswith("1 /")
    page.get_by_role("button", name="Play").click()
    page.wait_for_timeout(1200)
    page.get_by_role("button", name="Pause").click()
    fps = page.evaluate("window.__viewer.fps")
    assert not label.inner_text().startswith("1 /")
    page.get_by_role("button", name="Next frame").click()
    event = page.get_by_role("button", name=re.compile(r"heel strike at")).nth(2)
    t = float(re.search(r"at ([\d.]+) s", event.inner_text()).group(1))
    event.click()
    frame = int(label.inner_text().split("/")[0])
    assert abs((frame - 1) / 30.0 - t) < 0.05, (frame, t)
    page.wait_for_selector("figure[aria-label='Heel trajectory with detected events'] .main-svg")
    violations += axe_check(page, "viewer")
    page.screenshot(path=shots / "06-viewer.png", full_page=True)
    assert fps > 20, fps

    # tablet width
    page.set_viewport_size({"width": 820, "height": 1180})
    page.goto("/")
    page.get_by_test_id("patient-row").first.wait_for()
    page.screenshot(path=shots / "07-caseload-tablet.png")

    page.get_by_role("button", name="Log out").click()
    page.get_by_role("status").filter(has_text="logged out").wait_for()
    assert not violations, violations


def test_live_processing_status(page, dashboard, shots):
    """A job's state changes (queued, running, failed with its reason) appear without reload."""
    from telegait.server.core.db import session_scope
    from telegait.server.devices.models import Device
    from telegait.server.jobs.models import Job
    from telegait.server.recordings.models import Recording

    ctx = dashboard["ctx"]
    patient = dashboard["patients"][0]
    with session_scope(ctx.sessionmaker) as s:
        device = s.query(Device).filter_by(patient_id=uuid.UUID(patient["id"])).first()
        rec = Recording(patient_id=device.patient_id, device_id=device.id, uid=uuid.uuid4().hex,
                        kind="session", state="complete",
                        recorded_at=dt.datetime.now(dt.UTC))  # fmt: skip
        s.add(rec)
        s.flush()
        job = Job(kind="recordings.process", recording_id=rec.id, args={}, state="queued",
                  max_attempts=3)  # fmt: skip
        s.add(job)
        s.flush()
        job_id = job.id
    login(page, dashboard)
    page.goto(f"/patients/{patient['id']}")
    page.locator("[data-testid=session-row][data-state=queued]").wait_for()

    def set_state(state: str, error: str | None = None) -> None:
        with session_scope(ctx.sessionmaker) as s:
            j = s.get(Job, job_id)
            j.state, j.last_error = state, error

    set_state("running")
    page.locator("[data-testid=session-row][data-state=running]").wait_for(timeout=10_000)
    set_state("failed", "the recording's header says calibration")
    row = page.locator("[data-testid=session-row][data-state=failed]").first
    row.wait_for(timeout=10_000)
    assert "header says calibration" in row.inner_text()
    page.screenshot(path=shots / "08-live-status.png")


def test_session_expiry_and_unknown_token(page, dashboard):
    """An expired session and a revoked token both end at the login page with a notice."""
    login(page, dashboard)
    page.evaluate("""() => { const k = 'telegait.session';
        const s = JSON.parse(sessionStorage.getItem(k));
        s.token = 'tgu_invalid'; sessionStorage.setItem(k, JSON.stringify(s)); }""")
    page.reload()
    page.get_by_text("Your session expired").wait_for()
    assert page.get_by_label("E-mail").is_visible()


def test_spa_routes_and_api_404(dashboard):
    """Client routes answer index.html; unknown API paths stay JSON 404s."""
    base = dashboard["base_url"]
    r = httpx.get(f"{base}/patients/{uuid.uuid4()}")
    assert r.status_code == 200 and '<div id="root">' in r.text
    r = httpx.get(f"{base}/api/v1/nothing-here")
    assert r.status_code == 404 and r.json()["error"] == "not_found"
    headers = api_login(base, dashboard["email"], dashboard["password"])
    assert httpx.get(f"{base}/api/v1/auth/me", headers=headers).status_code == 200
