"""Play games in ``anc serve``'s page in a real browser, as a person at the keyboard would:
Debian's chromium, headless, driven by Selenium through Debian's chromedriver (nothing is
downloaded), real key presses and releases, the page's status read to decide what to do next.

The twin of ``scripts/hand_games.py``: the player holds ← until the squeeze reads what it aims
for (1.5-5 cm), waits 0.3-3 s (a busy one 0.3-1 s), releases the ball with space, and then
idles (``low``: a passive wall) or rolls bulges by holding ↑ in bursts (``high``), pressing ←
again when the squeeze slackens. A ``careless`` player releases the ball before squeezing it
(beside a robot that stands straight, it falls: a lost game). An ``instructed`` player reads
the instruction the page shows before each game (a study's) and plays ``low`` where it says
passive, else ``high``. Its habits are drawn from its
seed; the keys land when the real clock says, so a game is recorded data: the trace the
server saves is what replays exactly.

    python scripts/browser_player.py http://127.0.0.1:8000/ --games 2 --habits high --seed 1

Prints one JSON line a game: the outcome the page showed and the file the server saved.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
BROWSER_FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--window-size=1100,900")


@contextmanager
def browser() -> Iterator:
    """A headless chromium under Selenium (the machine's own browser and driver)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in BROWSER_FLAGS:
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        yield driver
    finally:
        driver.quit()


class Page:
    """The game's page as a player sees it: the status line's numbers and its keyboard."""

    def __init__(self, driver, url: str) -> None:
        from selenium.webdriver.common.action_chains import ActionChains
        from selenium.webdriver.common.by import By
        from selenium.webdriver.common.keys import Keys

        self.driver, self.keys, self.by = driver, Keys, By
        self.chain = ActionChains
        self.ratings = np.random.default_rng(0)  # (main seeds it from --seed)
        self.answers: list[int] = []  # every rating given, in order
        driver.get(url)
        self.status = driver.find_element(By.ID, "status")

    def participant(self) -> str:
        """The participant id the page shows (the server's)."""
        deadline = time.monotonic() + 15.0
        while not (shown := self.driver.find_element(self.by.ID, "player").text):
            if time.monotonic() > deadline:
                raise TimeoutError("the page shows no participant id")
            time.sleep(0.02)
        return shown

    def reload(self) -> None:
        """Reload the page, as a person pressing F5 would, and wait for it to be ready."""
        self.driver.refresh()
        self.status = self.driver.find_element(self.by.ID, "status")
        self.wait_for("idle", "done", timeout_s=15.0)

    def state(self) -> str:
        return self.status.get_attribute("data-state") or ""

    def wait_for(self, *states: str, timeout_s: float = 30.0) -> str:
        deadline = time.monotonic() + timeout_s
        while (state := self.state()) not in states:
            if time.monotonic() > deadline:
                raise TimeoutError(f"the page stayed '{state}', not {states}")
            time.sleep(0.02)
        return state

    def instruction(self) -> str:
        return self.driver.find_element(self.by.ID, "instruction").text

    def robot_label(self) -> str:
        """What the page says of the robot played (``anc serve --learn``; "" otherwise)."""
        return self.driver.find_element(self.by.ID, "robot-label").text

    def squeeze_cm(self) -> float:
        value = self.status.get_attribute("data-squeeze-cm")
        return float(value) if value else 0.0

    def start(self, partner: str | None = None) -> None:
        """Start a game (StopIteration once a study's games are all played)."""
        button = self.driver.find_element(self.by.ID, "start")
        deadline = time.monotonic() + 30.0
        while not (self.state() in ("idle", "over") and button.is_enabled()):
            if self.state() == "done":
                raise StopIteration("the study is complete")
            if self.state() == "questions":
                self.answer()
            if time.monotonic() > deadline:
                raise TimeoutError(f"the page stayed '{self.state()}'")
            time.sleep(0.02)
        if partner is not None:
            from selenium.webdriver.support.ui import Select

            Select(self.driver.find_element(self.by.ID, "partner")).select_by_value(partner)
        button.click()
        self.wait_for("playing", timeout_s=15.0)

    def answer(self) -> None:
        """Rate each of a study's questions (as the player's ``ratings`` draws) and send."""
        sets = self.driver.find_elements(self.by.CSS_SELECTOR, "#question-items fieldset")
        for k, fieldset in enumerate(sets):
            rating = int(self.ratings.integers(1, 8))
            fieldset.find_element(self.by.CSS_SELECTOR,
                                  f"input[name='q{k}'][value='{rating}']").click()
            self.answers.append(rating)
        self.driver.find_element(self.by.ID, "answer").click()
        deadline = time.monotonic() + 15.0
        while self.state() == "questions":
            if time.monotonic() > deadline:
                raise TimeoutError("the page kept asking its questions")
            time.sleep(0.02)

    def last_questions(self) -> None:
        """After a study's last game: its condition's questions, if the page asks them."""
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and self.state() not in ("done", "questions"):
            time.sleep(0.05)
        if self.state() == "questions":
            self.answer()

    def hold(self, key: str, seconds: float) -> None:
        """Press ``key`` (an arrow's name: LEFT, UP) and let it go ``seconds`` later."""
        name = getattr(self.keys, f"ARROW_{key}")
        self.chain(self.driver).key_down(name).pause(seconds).key_up(name).perform()

    def release(self) -> None:
        self.chain(self.driver).send_keys(" ").perform()

    def result(self) -> dict[str, str]:
        self.wait_for("over", "done", "questions", timeout_s=120.0)  # (done: a study's last
        # game; questions: a condition's last, when it asks some)
        return {"outcome": self.status.get_attribute("data-outcome"),
                "saved": self.status.get_attribute("data-saved")}


def play(page: Page, habits: str, rng: np.random.Generator, partner: str | None) -> dict:
    """One game by a player of ``habits`` whose choices ``rng`` draws."""
    page.start(partner)
    robot = page.robot_label()
    if habits == "instructed":
        habits = "low" if "passive" in page.instruction().lower() else "high"
    aim_cm = 0.0 if habits == "careless" else rng.uniform(1.5, 5.0)
    time.sleep(rng.uniform(0.2, 0.8))  # looks at the picture, then starts
    began = time.monotonic()
    while page.squeeze_cm() < aim_cm and time.monotonic() - began < 6.0:
        page.hold("LEFT", rng.uniform(0.1, 0.4))  # a tap, or a short hold
        time.sleep(rng.uniform(0.2, 0.4))  # watches the wall settle
    time.sleep(rng.uniform(0.3, 1.0 if habits == "high" else 3.0))
    page.release()
    delay = rng.uniform(0.2, 1.0)
    released = time.monotonic()
    while page.state() == "playing":
        if habits == "high" and time.monotonic() - released > delay:
            page.hold("UP", rng.uniform(1.5, 3.0))
            if page.squeeze_cm() < 0.5 * aim_cm:
                page.hold("LEFT", 0.1)
        else:
            time.sleep(0.1)
    return {"habits": habits, "aim_cm": round(aim_cm, 2), "robot": robot, **page.result()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("url", help="the page anc serve printed")
    parser.add_argument("--games", type=int, default=1)
    parser.add_argument("--habits", choices=("low", "high", "careless", "instructed"),
                        default="low")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--partner", default=None, help="a partner's id on the page "
                        "(baseline:straight, robot:NAME); default: the page's first")
    parser.add_argument("--reload-every", type=int, default=0,
                        help="reload the page after every K games (0: never)")
    parser.add_argument("--screenshot", type=Path, default=None,
                        help="save the page as it stands after the last game (PNG)")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    with browser() as driver:
        page = Page(driver, args.url)
        page.ratings = np.random.default_rng([args.seed, 1])
        for k in range(args.games):
            if k and args.reload_every and k % args.reload_every == 0:
                page.reload()
            try:
                game = play(page, args.habits, rng, args.partner)
            except StopIteration:  # (a study's participant has played every game)
                break
            print(json.dumps({**game, "participant": page.participant()}), flush=True)
        page.last_questions()
        if page.answers:
            print(json.dumps({"answers": page.answers}), flush=True)
        if args.screenshot is not None:
            time.sleep(1.0)  # (the learning message follows the outcome)
            driver.save_screenshot(str(args.screenshot))


if __name__ == "__main__":
    sys.exit(main())
