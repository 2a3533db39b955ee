"""The served Rerun web viewer, in a real headless Chromium.

`pe-ros launch demo --serve-viewer` serves the viewer on a loopback address; the page must load,
its <canvas> must show the pursuit (pursuers and evaders in their colours, not just the loading
screen or the welcome page), the ports must be bound to 127.0.0.1 only, and nothing may listen
on them once the run is interrupted. The screenshot is saved under the test's tmp dir; its path is
printed (`pytest -s`), recorded as the `screenshot` user property (junit XML with
junit_family=xunit1) and added as a report section (shown on failure, or with `-rA`).

Chromium: scripts/install_browser.sh (or PE_ROS_CHROMIUM=/path/to/chromium). The browser is
driven with Playwright from pip; `playwright install` is not needed (the system Chromium is used).
WebGL comes from SwiftShader, so no GPU is needed.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pe_ros.viz.rerun_logger import EVADER_COLOR, PURSUER_COLOR

pytestmark = pytest.mark.ros

BIND = "127.0.0.1"
CHROMIUM_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
                 "--ignore-gpu-blocklist"]
RENDER_TIMEOUT = 60.0
# Calibrated on Rerun 0.41 + Chromium 150 + SwiftShader at 1280x800: the "Loading Application
# Bundle" screen has a grey-level std of ~1.1 and 2 colours; the welcome page (viewer up, no
# data) ~25 and ~980 colours but no pursuer/evader pixels; the pursuit ~21-25, ~3600 colours,
# ~300-600 pursuer and ~35-40 evader pixels.
MIN_STD = 8.0
MIN_COLOURS = 500
MIN_PURSUER_PX = 100
MIN_EVADER_PX = 15
COLOUR_TOL = 20   # per channel


def _chromium() -> str | None:
    for cand in (os.environ.get("PE_ROS_CHROMIUM"), "/usr/bin/chromium",
                 shutil.which("chromium"), shutil.which("chromium-browser")):
        if cand and os.access(cand, os.X_OK):
            return cand
    return None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((BIND, 0))
        return int(s.getsockname()[1])


def _listeners(port: int) -> list[str]:
    """Local addresses of the TCP sockets listening on `port` (from /proc/net/tcp{,6})."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            local, state = fields[1], fields[3]
            addr_hex, port_hex = local.split(":")
            if state != "0A" or int(port_hex, 16) != port:   # 0A = LISTEN
                continue
            raw = bytes.fromhex(addr_hex)
            if len(raw) == 4:
                found.append(socket.inet_ntop(socket.AF_INET, raw[::-1]))
            else:   # four little-endian 32-bit words
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                found.append(socket.inet_ntop(socket.AF_INET6, words))
    return found


def _non_loopback_address() -> str | None:
    """An IPv4 address of this machine that is not loopback, if it has one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("10.255.255.255", 1))   # no packet is sent
            addr = s.getsockname()[0]
        except OSError:
            return None
    return None if addr.startswith("127.") or addr == "0.0.0.0" else addr


def _connects(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=1.0):
            return True
    except OSError:
        return False


def _kill_leftover_viewer(web_port: int) -> list[int]:
    """End (by pid) a `rerun --serve-web` of this test that outlived the launcher."""
    killed = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"--serve-web" in argv and b"--web-viewer-port" in argv and \
                argv[argv.index(b"--web-viewer-port") + 1:][:1] == [str(web_port).encode()]:
            try:
                os.kill(int(entry.name), signal.SIGKILL)
                killed.append(int(entry.name))
            except OSError:
                pass
    return killed


def _wait_http_200(url: str, proc: subprocess.Popen, timeout: float) -> None:
    end = time.monotonic() + timeout
    last = ""
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise AssertionError(f"the launcher exited ({proc.returncode}) before serving {url}")
        try:
            with urllib.request.urlopen(url, timeout=2) as resp:
                if resp.status == 200:
                    return
                last = f"HTTP {resp.status}"
        except (urllib.error.URLError, OSError) as e:
            last = repr(e)
        time.sleep(0.25)
    raise AssertionError(f"{url} did not answer HTTP 200 within {timeout} s (last: {last})")


def image_stats(img: Image.Image) -> dict[str, float]:
    a = np.asarray(img.convert("RGB")).astype(np.int16)
    grey = a.mean(axis=2)
    flat = a.reshape(-1, 3)
    colours = np.unique(flat[:, 0].astype(np.int32) << 16 | flat[:, 1].astype(np.int32) << 8
                        | flat[:, 2].astype(np.int32)).size

    def near(colour: tuple[int, int, int]) -> int:
        return int((np.abs(a - np.array(colour)).max(axis=2) <= COLOUR_TOL).sum())

    return {"std": float(grey.std()), "colours": float(colours),
            "pursuer_px": float(near(PURSUER_COLOR)), "evader_px": float(near(EVADER_COLOR))}


def shows_pursuit(s: dict[str, float]) -> bool:
    return (s["std"] >= MIN_STD and s["colours"] >= MIN_COLOURS
            and s["pursuer_px"] >= MIN_PURSUER_PX and s["evader_px"] >= MIN_EVADER_PX)


def _fmt(s: dict[str, float]) -> str:
    return (f"std={s['std']:.1f} colours={s['colours']:.0f} "
            f"pursuer_px={s['pursuer_px']:.0f} evader_px={s['evader_px']:.0f}")


def test_blank_pages_do_not_pass_for_a_rendered_viewer() -> None:
    """The predicate can fail: the loading screen (near-uniform dark) and a page of other
    colours are not taken for the pursuit."""
    loading = Image.new("RGB", (1280, 800), (12, 16, 17))
    loading.paste((23, 21, 21), (0, 0, 1280, 44))
    assert not shows_pursuit(image_stats(loading))
    noise = Image.fromarray(np.random.default_rng(0).integers(0, 100, (800, 1280, 3), np.uint8))
    assert not shows_pursuit(image_stats(noise))   # busy, but neither pursuer nor evader


def _screenshot_canvas(page, path: Path) -> Image.Image:  # type: ignore[no-untyped-def]
    # the page clipped to the canvas, not the element's own screenshot: that one first waits
    # for the element to be "stable" (same box for two animation frames), which a viewer
    # still laying out its panels on a loaded machine did not reach in 24 s (seen on a
    # fresh clone with two test workers); the loop around this call retries until the
    # pursuit shows or RENDER_TIMEOUT passes
    box = page.locator("canvas").first.bounding_box()
    if box is None or box["width"] < 1 or box["height"] < 1:
        page.screenshot(path=str(path))
    else:
        page.screenshot(path=str(path), clip=box)
    with Image.open(path) as im:
        return im.convert("RGB")


def test_served_viewer_renders_the_pursuit_in_headless_chromium(tmp_path: Path,
                                                                request) -> None:
    chromium = _chromium()
    if chromium is None:
        pytest.fail("chromium is missing (looked for $PE_ROS_CHROMIUM, /usr/bin/chromium, "
                    "chromium, chromium-browser on PATH): run scripts/install_browser.sh "
                    "as root or `apt-get install -y chromium`")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("the Python package playwright is missing: pip install -r "
                    "requirements/dev.txt (no `playwright install` needed)")

    web, grpc = _free_port(), _free_port()
    while grpc == web:
        grpc = _free_port()
    grpc_url = f"rerun+http://{BIND}:{grpc}/proxy"
    page_url = f"http://{BIND}:{web}/?url={urllib.parse.quote(grpc_url, safe='')}"
    out = tmp_path / "run"
    # demo at 0.1x real time: the first capture (5.9 s) comes ~60 s in, so a slowly loading
    # bundle still finds the evaders uncaught (red, not grey). The evader_px 4-10 of three
    # fresh-clone runs were not that, though: the screenshots showed uncaught evaders hidden
    # under their predicted intercept points and "p->e @ t" labels (in the eq. 7 modes the
    # intercept point is the target itself); the logger now draws vehicles above them
    # (tests/viz/test_rerun_logger_intercepts.py)
    proc = subprocess.Popen(
        [sys.executable, "-m", "pe_ros.cli", "launch", "demo", "--serve-viewer",
         "--bind", BIND, "--web-port", str(web), "--grpc-port", str(grpc), "--rtf", "0.1",
         "--output", str(out), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    shot = tmp_path / "web_viewer.png"
    first_shot = tmp_path / "web_viewer_first.png"
    stats: dict[str, float] = {}
    first_stats: dict[str, float] = {}
    console_errors: list[str] = []
    stdout = stderr = ""
    try:
        _wait_http_200(f"http://{BIND}:{web}/", proc, timeout=30)

        # bound to loopback only
        for port in (web, grpc):
            addrs = _listeners(port)
            assert addrs, f"nothing listens on port {port}"
            assert set(addrs) == {BIND}, f"port {port} listens on {addrs}, not only {BIND}"
        other = _non_loopback_address()
        if other is not None:
            assert not _connects(other, web), f"the viewer answers on {other}:{web}"
            assert not _connects(other, grpc), f"the gRPC server answers on {other}:{grpc}"

        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
            try:
                context = browser.new_context(viewport={"width": 1280, "height": 800})
                try:
                    page = context.new_page()
                    page.on("console", lambda m: console_errors.append(m.text)
                            if m.type == "error" else None)
                    response = page.goto(page_url, wait_until="load", timeout=30_000)
                    assert response is not None and response.status == 200
                    # usually still the "Loading Application Bundle" screen: for comparison
                    page.screenshot(path=str(first_shot))
                    with Image.open(first_shot) as im:
                        first_stats = image_stats(im)
                    page.wait_for_selector("canvas", state="attached", timeout=30_000)
                    end = time.monotonic() + RENDER_TIMEOUT
                    while True:
                        stats = image_stats(_screenshot_canvas(page, shot))
                        if shows_pursuit(stats) or time.monotonic() > end:
                            break
                        time.sleep(0.5)
                finally:
                    context.close()
            finally:
                browser.close()
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            stdout, stderr = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, stderr = proc.communicate()
            _kill_leftover_viewer(web)   # its own session: not ended with the launcher

    print(f"\nweb viewer screenshot: {shot} ({_fmt(stats)})")
    print(f"screenshot right after the page loaded: {first_shot} ({_fmt(first_stats)})")
    # what the record_property fixture does, minus its warning under --junitxml (xunit2),
    # which this suite's filterwarnings=error would turn into an error
    request.node.user_properties.append(("screenshot", str(shot)))
    request.node.user_properties.append(("screenshot_stats", _fmt(stats)))
    request.node.add_report_section("call", "web viewer screenshot", f"{shot}\n{_fmt(stats)}")
    errors = [e.splitlines()[0][:160] for e in console_errors[-5:] if e]
    assert shows_pursuit(stats), (
        f"the viewer did not show the pursuit within {RENDER_TIMEOUT} s: {_fmt(stats)} (need "
        f"std>={MIN_STD}, colours>={MIN_COLOURS}, pursuer_px>={MIN_PURSUER_PX}, "
        f"evader_px>={MIN_EVADER_PX}); see {shot}; console errors: {errors}")

    assert proc.returncode in (0, 1), stdout + stderr   # 1 = interrupted, 0 = run finished first
    assert "Traceback" not in stderr, stderr
    # stopped: nothing listens any more (the viewer is given a few seconds to exit)
    end = time.monotonic() + 10
    while (_listeners(web) or _listeners(grpc)) and time.monotonic() < end:
        time.sleep(0.2)
    still = {port: _listeners(port) for port in (web, grpc) if _listeners(port)}
    leftovers = _kill_leftover_viewer(web) if still else []
    assert not still, f"still listening after the run was stopped: {still} (killed {leftovers})"
