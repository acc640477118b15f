"""The console page in a real browser (Debian's Chromium, headless, driven by Selenium) against a real
``linkkb serve`` on the household KB: what a person sees in each view, typing into the ask box, the
token (a clear message without it), the server's errors as text, an axe-core accessibility check,
and a screenshot of each view kept under the test run's output."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.support.ui import Select

from browser import axe_violations, browser, wait_for, wait_text
from servers import AUTH, TOKEN, free_port, start_server, stop, wait_healthy

HOUSEHOLD = Path(__file__).resolve().parents[1] / "ontology" / "data" / "household.jsonl"
MOVES = [("2027-01-05T08:00:00Z", "kitchen", "in_sink"), ("2027-01-05T09:00:00Z", "kitchen", "on_counter"),
         ("2027-01-05T12:00:00Z", "dining_room", "on_dining_table")]


def import_household(folder: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "linkkb.app.cli", "import", "--kb", str(folder), str(HOUSEHOLD)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """``linkkb serve`` with a token on the household KB, plus one red cup seen at three times."""
    folder = tmp_path_factory.mktemp("console") / "kb"
    import_household(folder)
    port = free_port()
    proc = start_server(["--kb", str(folder), "--token", TOKEN, "--reasoner", "cooccur"], port)
    url = f"http://127.0.0.1:{port}"
    try:
        wait_healthy(url, proc)
        moves = [{"object_id": "red-mug", "time": t, "source": "robot",
                  "properties": {"class": "cup", "color": "red", "material": "ceramic", "room": room, "location": loc}}
                 for t, room, loc in MOVES]
        r = httpx.post(url + "/observations", json={"observations": moves}, headers=AUTH, timeout=60)
        assert r.status_code == 201, r.text
        yield url
    finally:
        stop(proc)


@pytest.fixture(scope="module")
def shots(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("console-screenshots")


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    yield from browser(tmp_path_factory.mktemp("chromium"))


def api(server: str, path: str) -> dict:
    r = httpx.get(server + path, headers=AUTH, timeout=60)
    assert r.status_code == 200, r.text
    return r.json()


def visit(driver, server: str, view: str, token: str = TOKEN) -> None:
    """Open a view with the token kept in the browser, as a person who gave it once would."""
    driver.get(server + "/health")
    driver.execute_script("localStorage.setItem('linkkb-console-token', arguments[0])", token)
    driver.get(f"{server}/#{view}")


def ask_place(server: str, at: str | None = None) -> dict:
    body = {"object": "red-mug", "target": ["room", "location"], "top_k": None, **({"at": at} if at else {})}
    r = httpx.post(server + "/ask", json=body, headers=AUTH, timeout=60)
    assert r.status_code == 200, r.text
    return r.json()


def shoot(driver, shots: Path, name: str) -> None:
    path = shots / f"{name}.png"
    assert driver.save_screenshot(str(path)) and path.stat().st_size > 10_000, path
    print(f"screenshot: {path}")


def serious(violations: list[dict]) -> list[dict]:
    return [v for v in violations if v["impact"] in ("serious", "critical")]


def test_without_the_token_the_page_says_so_and_with_it_lists_the_objects(server, driver, shots):
    visit(driver, server, "objects", token="")
    driver.execute_script("localStorage.clear()")
    driver.get(server + "/")
    notice = wait_text(driver, "#notice", "needs a token")
    assert "--token" in notice.text
    wait_text(driver, "#object-table", "needs a token")            # the view says it too, as text
    field = driver.find_element(By.ID, "token")
    field.send_keys(TOKEN, Keys.ENTER)
    rows = wait_for(driver, "table.objects tbody tr", count=50)
    assert len(rows) == 50                                          # one page of 99 objects
    page = api(server, "/console/objects?limit=50")
    first = page["objects"][0]
    cells = rows[0].find_elements(By.TAG_NAME, "td")
    assert [c.text for c in cells[:3]] == [first["object_id"], first["class"], str(first["observations"])]
    assert f"{page['total']} known objects" in driver.find_element(By.CSS_SELECTOR, "table.objects caption").text
    wait_text(driver, "table.objects tbody tr td.predicted", "%")  # the predicted place filled in
    shoot(driver, shots, "objects")
    assert serious(axe_violations(driver)) == []


def test_the_class_filter_and_the_pager(server, driver):
    visit(driver, server, "objects")
    wait_for(driver, "table.objects tbody tr", count=50)
    Select(driver.find_element(By.ID, "class-filter")).select_by_value("cup")
    cups = api(server, "/console/objects?class=cup&limit=1000")
    wait_text(driver, "table.objects caption", f"{cups['total']} known object")
    classes = {r.find_elements(By.TAG_NAME, "td")[1].text for r in driver.find_elements(By.CSS_SELECTOR, "table.objects tbody tr")}
    assert classes == {"cup"} and cups["total"] > 1
    Select(driver.find_element(By.ID, "class-filter")).select_by_value("")
    wait_text(driver, ".pager", "1-50 of 99")
    driver.find_element(By.XPATH, "//button[text()='Next']").click()
    wait_text(driver, ".pager", "51-99 of 99")
    filter_box = driver.find_element(By.ID, "filter")
    filter_box.send_keys("red-mug")
    wait_text(driver, "table.objects caption", "1 known object")


def test_one_objects_timeline_and_its_place_now_and_then(server, driver, shots):
    visit(driver, server, "object/red-mug")
    dots = wait_for(driver, "svg.timeline circle.sighting", count=3)
    assert len(dots) == 3
    bars = wait_for(driver, "#place figure:first-child .bar-row", count=2)
    joint = ask_place(server)
    rooms: dict[str, float] = {}
    for (room, _), p in zip(joint["values"], joint["probabilities"]):
        rooms[room] = rooms.get(room, 0.0) + p
    top = bars[0].get_attribute("data-label")
    assert top == "dining_room" == max(rooms, key=rooms.get)      # the last sighting's room leads now
    assert abs(float(bars[0].get_attribute("data-p")) - rooms[top]) < 1e-6
    answered = driver.find_element(By.CSS_SELECTOR, "#place .answered").text
    assert "persistence+cooccur" in answered and "cooccur 0.1.0" in answered
    wait_for(driver, "#place #joint-grid tbody tr", count=2)
    shoot(driver, shots, "object")
    at = driver.find_element(By.ID, "at")
    at.send_keys("2027-01-05T09:30:00Z", Keys.ENTER)
    wait_text(driver, "#place .answered", "At 2027-01-05T09:30:00Z")
    then = ask_place(server, "2027-01-05T09:30:00Z")
    best = " / ".join(max(zip(then["probabilities"], then["values"]))[1])
    place = driver.find_elements(By.CSS_SELECTOR, "#place figure")[1].find_elements(By.CSS_SELECTOR, ".bar-row")
    assert place[0].get_attribute("data-label") == best               # the answer for that time
    at.clear()
    at.send_keys("yesterday", Keys.ENTER)
    error = wait_text(driver, "#place .error", "error 422")
    assert "ISO-8601" in error.text                                # the server's own message
    driver.get(server + "/#object/no-such-thing")
    wait_text(driver, ".error", "no object 'no-such-thing'")


def test_the_ask_box_draws_as_one_types_and_reads_words(server, driver, shots):
    visit(driver, server, "ask")
    box = wait_for(driver, "#ask-input")[0]
    box.send_keys("class=cup material=glass")
    read = wait_text(driver, "#read-as", "material=glass")
    assert "known class=cup material=glass -> location" in read.text
    answer = httpx.post(server + "/ask", json={"known": {"class": "cup", "material": "glass"}, "target": "location"},
                        headers=AUTH, timeout=60).json()
    best = max(zip(answer["probabilities"], answer["values"]))[1]
    assert wait_for(driver, "#ask-out .bar-row")[0].get_attribute("data-label") == best
    box.send_keys("s")                                              # glasss: the server's suggestion shows
    wait_text(driver, "#ask-out .error", "glass")
    box.clear()
    box.send_keys("where is the red cup")
    read = wait_text(driver, "#read-as", "read as:")
    assert "class=cup" in read.text and "color=red" in read.text and "room x location" in read.text
    grid = wait_for(driver, "#joint-grid tbody tr", count=2)
    assert grid[0].find_element(By.TAG_NAME, "th").text.endswith("%)")
    shoot(driver, shots, "ask")
    assert serious(axe_violations(driver)) == []
    box.send_keys(Keys.ENTER)                                       # find among the known objects
    found = wait_for(driver, "table.found tbody tr")
    expect = httpx.post(server + "/find", json={"description": "where is the red cup", "top_k": 20}, headers=AUTH,
                        timeout=60).json()["objects"]
    ids = [r.find_element(By.TAG_NAME, "a").text for r in found]
    assert ids == [o["object_id"] for o in expect] and "red-mug" in ids


def test_the_home_is_shaded_by_where_the_object_is_with_the_search_order(server, driver, shots):
    visit(driver, server, "home/red-mug")
    rooms = wait_for(driver, "svg.plan g.room", count=3)
    home = api(server, "/console/home?object=red-mug")
    assert len(rooms) == len(home["areas"])
    drawn = {g.get_attribute("data-room"): float(g.get_attribute("data-p")) for g in rooms}
    assert max(drawn, key=drawn.get) == home["areas"][0]["name"] == "dining_room"
    order = wait_for(driver, "#search-order li")
    first = home["plan"]["order"][0]
    assert order[0].text.startswith(" / ".join(first["place"]))
    assert len(driver.find_elements(By.CSS_SELECTOR, "svg.plan line.door")) == len(home["doors"]) > 0
    in_home = [p["name"] for a in home["areas"] if a["name"] == "kitchen" for p in a["places"] if p["in_home"]]
    assert "in_sink" in in_home                                    # the planner's furniture is drawn
    shoot(driver, shots, "home")
    assert serious(axe_violations(driver)) == []


def test_sparql_results_as_a_table_errors_as_text_and_no_updates(server, driver, shots):
    visit(driver, server, "sparql")
    wait_for(driver, "#sparql-text")
    driver.find_element(By.ID, "sparql-run").click()
    rows = wait_for(driver, "#sparql-table tbody tr", count=20)
    heads = [th.text for th in driver.find_elements(By.CSS_SELECTOR, "#sparql-table thead th")]
    assert heads == ["?object", "?class", "?room", "?location"] and len(rows) == 20
    assert driver.find_element(By.ID, "sparql-update").get_attribute("disabled") is not None
    shoot(driver, shots, "sparql")
    assert serious(axe_violations(driver)) == []
    text = driver.find_element(By.ID, "sparql-text")
    text.clear()
    text.send_keys("SELECT ?x WHERE { ?x ?y }")
    driver.find_element(By.ID, "sparql-run").click()
    wait_text(driver, "#sparql-out .error", "error 400")
    text.clear()
    text.send_keys("ASK { ?o lk:ofObject <urn:linkkb:object:red-mug> }")
    driver.find_element(By.ID, "sparql-run").click()
    wait_text(driver, "#sparql-boolean", "ASK: true")


def test_health_shows_the_data_version_counts_and_sources(server, driver, shots):
    visit(driver, server, "health")
    facts = wait_text(driver, "#health-facts", "data version")
    status = api(server, "/console/status")
    assert status["data_version"] in facts.text
    counts = driver.find_elements(By.CSS_SELECTOR, "#health-counts tbody td")
    assert [c.text for c in counts[:2]] == [f"{status['counts']['observations']:,}", f"{status['counts']['objects']:,}"]
    assert status["counts"]["objects"] == 99
    assert wait_text(driver, "#health-sources tbody", "robot")
    shoot(driver, shots, "health")
    assert serious(axe_violations(driver)) == []


def test_the_api_page_loads_offline_from_the_package_with_the_token(server, driver):
    visit(driver, server, "objects")
    driver.get(server + "/docs")
    wait_for(driver, "body[data-loaded='yes']")
    wait_text(driver, "#swagger-ui", "/console/objects")
    resources = driver.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    assert resources and all(r.startswith(server) for r in resources), resources


def test_linkkb_console_serves_the_page_and_prints_its_address(tmp_path, driver):
    folder = tmp_path / "kb"
    import_household(folder)
    proc = subprocess.Popen([sys.executable, "-m", "linkkb.app.cli", "console", "--kb", str(folder),
                             "--reasoner", "cooccur"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("linkkb console: http://127.0.0.1:") and "#token=" in line, line
        address = line.split(": ", 1)[1].strip()
        wait_healthy(address.split("/#")[0], proc)
        driver.get(address)
        wait_for(driver, "table.objects tbody tr", count=50)
        assert "token=" not in driver.current_url                     # taken out of the address bar
        status = httpx.get(address.split("/#")[0] + "/console/status", timeout=30)
        assert status.status_code == 401                              # a fresh token guards it
        assert json.loads(status.text)["error"].startswith("missing or wrong token")
    finally:
        stop(proc)


def test_the_console_on_the_warehouse_domain(tmp_path, driver, shots):
    """The second domain: zones holding slots instead of rooms holding locations, its own words."""
    from linkkb.ontology.generators.warehouse import DATA_FILE

    folder = tmp_path / "warehouse"
    r = subprocess.run([sys.executable, "-m", "linkkb.app.cli", "import", "--kb", str(folder), "--schema", "warehouse",
                        str(DATA_FILE)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    port = free_port()
    proc = start_server(["--kb", str(folder), "--token", TOKEN, "--reasoner", "cooccur"], port)
    url = f"http://127.0.0.1:{port}"
    try:
        wait_healthy(url, proc)
        driver.get(url + f"/#token={TOKEN}")
        page = api(url, "/console/objects?limit=50")
        rows = wait_for(driver, "table.objects tbody tr", count=min(50, page["total"]))
        assert rows[0].find_elements(By.TAG_NAME, "td")[1].text == page["objects"][0]["class"]
        wait_text(driver, "table.objects tbody tr td.predicted", "%")
        oid = page["objects"][0]["object_id"]
        driver.get(url + f"/#object/{oid}")
        bars = wait_for(driver, "#place figure:first-child .bar-row", count=2)
        assert "P(zone)" in driver.find_element(By.CSS_SELECTOR, "#place figure:first-child figcaption").text
        joint = httpx.post(url + "/ask", json={"object": oid, "target": ["zone", "slot"], "top_k": None}, headers=AUTH, timeout=60).json()
        zones: dict[str, float] = {}
        for (zone, _), p in zip(joint["values"], joint["probabilities"]):
            zones[zone] = zones.get(zone, 0.0) + p
        assert bars[0].get_attribute("data-label") == max(zones, key=zones.get)
        driver.get(url + "/#ask")
        box = wait_for(driver, "#ask-input")[0]
        box.send_keys("class=tote")
        wait_text(driver, "#read-as", "known class=tote -> slot")
        wait_for(driver, "#ask-out .bar-row", count=2)
        driver.get(url + f"/#home/{oid}")
        areas = wait_for(driver, "svg.plan g.room", count=2)
        home = api(url, f"/console/home?object={oid}")
        assert home["roles"] == ["zone", "slot"] and home["plan"] is None and len(areas) == len(home["areas"])
        wait_text(driver, "#home-out", "no search order")
        shoot(driver, shots, "warehouse-home")
    finally:
        stop(proc)
