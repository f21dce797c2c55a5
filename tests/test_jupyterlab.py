"""JupyterLab as a person uses it: a real `jupyter lab` on loopback, a real headless Chromium
driven by selenium, a notebook opened on the kernel "Python (reacher)" and run top to bottom from
the Run menu at the smoke profile; the rendered figure and the progress bars must be in the page.

The browser is Debian's (``apt-get install chromium chromium-driver``; `.ci/run` installs it);
without it the test is skipped with that message.
"""

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request

import nbformat
import pytest

from reacher.reporting.notebooks import notebook_paths

CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")
BROWSER_INSTALLED = bool(CHROMIUM and CHROMEDRIVER)
NOTEBOOK = "03_training_algorithms"
"""The notebook run in the browser: at smoke it trains (tqdm bars as widgets) and draws figures, in
259 s in the browser beside a one-core sweep on 2 cores (notebook 05, run here before, took 505 s
the same way). Its smoke execution here stands for papermill's in ``test_notebooks``, which
skips it where a browser is installed, and is checked the same way."""

pytestmark = [
    pytest.mark.usefixtures("no_orphans"),
    pytest.mark.skipif(not BROWSER_INSTALLED,
                       reason="no headless browser: install Debian's chromium and chromium-driver "
                              "(sudo apt-get install chromium chromium-driver) to run the JupyterLab test"),
]


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def smoke_copy(folder) -> str:
    """The notebook with ``profile = "smoke"`` injected after its parameters cell, as papermill does."""
    path = next(p for p in notebook_paths() if p.stem == NOTEBOOK)
    notebook = nbformat.read(path, as_version=4)
    index = next(i for i, cell in enumerate(notebook.cells) if "parameters" in cell.metadata.get("tags", []))
    notebook.cells.insert(index + 1, nbformat.v4.new_code_cell('profile = "smoke"'))
    nbformat.write(notebook, folder / path.name)
    return path.name


@pytest.fixture
def lab(tmp_path):
    """A JupyterLab server on loopback whose root is a folder holding the smoke copy; yields its URL
    and token. Its settings live in the test's folder: all cells in the page (no windowing, so
    that every cell can be read), no news or update checks (no network)."""
    root, settings = tmp_path / "lab", tmp_path / "settings"
    root.mkdir()
    for plugin, values in {"@jupyterlab/notebook-extension/tracker": {"windowingMode": "none"},
                           "@jupyterlab/apputils-extension/notification": {"fetchNews": "false",
                                                                          "checkForUpdates": False}}.items():
        folder = settings / plugin.split("/")[0] / plugin.split("/")[1]
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{plugin.split('/')[2]}.jupyterlab-settings").write_text(json.dumps(values))
    name = smoke_copy(root)
    port, token = free_port(), "reacher-test"
    env = {**os.environ, "REACHER_OUTPUT": str(tmp_path / "output"), "JUPYTERLAB_SETTINGS_DIR": str(settings),
           "JUPYTERLAB_WORKSPACES_DIR": str(tmp_path / "workspaces")}
    server = subprocess.Popen(
        [sys.executable, "-m", "jupyter", "lab", "--no-browser", "--ServerApp.ip=127.0.0.1",
         f"--ServerApp.port={port}", f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={root}",
         "--LabApp.news_url=None", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
         *(["--allow-root"] if os.geteuid() == 0 else [])],  # CI runs as root
        env=env, stdout=subprocess.DEVNULL, stderr=open(tmp_path / "lab.log", "w"), start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                urllib.request.urlopen(f"{url}/api/status?token={token}", timeout=2)
                break
            except OSError:
                assert server.poll() is None, f"jupyter lab exited: {(tmp_path / 'lab.log').read_text()[-2000:]}"
                assert time.monotonic() < deadline, "jupyter lab did not answer within 60 s"
                time.sleep(0.5)
        yield f"{url}/lab/tree/{name}?token={token}"
    finally:
        if server.poll() is None:
            os.killpg(server.pid, 15)  # the server and its kernels
            try:
                server.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(server.pid, 9)
                server.wait()


@pytest.fixture
def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for argument in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,1000"):
        options.add_argument(argument)
    driver = webdriver.Chrome(options=options, service=Service(CHROMEDRIVER))
    try:
        yield driver
    finally:
        driver.quit()


def wait_for(condition, seconds: float, what: str):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(1.0)
    pytest.fail(f"{what} did not happen within {seconds:.0f} s")



def test_a_notebook_runs_in_jupyterlab_in_a_real_browser(lab, browser, tmp_path, monkeypatch):
    from selenium.webdriver.common.by import By

    from test_notebooks import check_figures, check_training_algorithms_tables

    def find(selector):
        return browser.find_elements(By.CSS_SELECTOR, selector)

    browser.get(lab)
    wait_for(lambda: find(".jp-Notebook .jp-Cell"), 90, "the notebook's cells appearing")
    kernel = wait_for(lambda: [e.text for e in find(".jp-Toolbar-kernelName") if e.text not in ("", "No Kernel")],
                      90, "a kernel starting (its name in the toolbar)")
    assert "Python (reacher)" in kernel, f"the notebook opened on kernel {kernel}, not 'Python (reacher)'"

    # Run → Run All Cells, as a person does it
    next(e for e in find(".lm-MenuBar-itemLabel") if e.text == "Run").click()
    wait_for(lambda: find("li.lm-Menu-item[data-command='runmenu:run-all']"), 10, "the Run menu")[0].click()

    code_cells = len(find(".jp-CodeCell"))
    assert code_cells >= 5

    def finished():
        prompts = [e.text for e in find(".jp-CodeCell .jp-InputArea-prompt")]
        errors = [e.text for e in find(".jp-OutputArea-output") if "Traceback" in e.text]
        assert not errors, f"a cell failed in the browser: {errors[0][-1500:]}"
        return len(prompts) == code_cells and all(p.strip("[]: ").isdigit() for p in prompts)

    wait_for(finished, 1800, "every cell executing")
    figures = [e for e in find(".jp-OutputArea-output img") if e.get_property("naturalWidth") >= 100]
    assert figures, "no figure was rendered in the page"
    page = browser.find_element(By.CSS_SELECTOR, "body").text
    assert "IProgress not found" not in page
    assert find(".jp-OutputArea-output .widget-progress, .jp-OutputArea-output .jupyter-widgets progress, "
                ".jp-OutputArea-output .widget-hprogress"), "the progress bars are not widgets in the page"
    output = tmp_path / "output"  # the server's REACHER_OUTPUT, where the checks read the records too
    monkeypatch.setenv("REACHER_OUTPUT", str(output))
    check_figures(page, output, NOTEBOOK)
    check_training_algorithms_tables(output / "results" / "smoke" / "tables")
