"""The strip of numbers under a picture: time, phase, the current and episode-peak linear
and angular acceleration against their limits (conf/task), and which feet touch."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from lunar_exp.sim.names import LEGS

BACKGROUND = (18, 18, 22)
TEXT = (230, 230, 230)
DIM = (140, 140, 150)
BAR = (90, 160, 230)
PEAK = (250, 200, 60)
OVER = (235, 80, 70)
CONTACT_ON = (90, 210, 110)
CONTACT_OFF = (70, 70, 80)


@dataclass
class StripState:
    """What one frame's strip shows."""
    time: float                 # s since the episode start
    phase: str
    lin_acc: float              # m/s^2, the task's impact measure at this physics substep
    peak_lin_acc: float         # episode peak so far (the task's metric)
    ang_acc: float              # rad/s^2
    peak_ang_acc: float
    contacts: np.ndarray        # (4,) bool, in LEGS order
    note: str = ""              # "slow motion 1/10", "ended: success", ...


def _font(size: int):
    try:
        return ImageFont.load_default(size=size)
    except TypeError:                      # Pillow without FreeType: one fixed size
        return ImageFont.load_default()


class Strip:
    """Draws StripState rows of width x height pixels; limits: {"lin_acc": (limit, abort),
    "ang_acc": (...)} from conf/task."""

    def __init__(self, width: int, height: int, title: str, limits: dict):
        self.width, self.height, self.title, self.limits = width, height, title, limits
        self.line = max((height - 6) // 5, 8)     # five rows
        self.font = _font(int(self.line * 0.8))
        self._title = None

    def draw(self, s: StripState) -> np.ndarray:
        img = Image.new("RGB", (self.width, self.height), BACKGROUND)
        d = ImageDraw.Draw(img)
        pad, h = 8, self.line
        if self._title is None:                       # the same on every frame
            self._title = self._fit(d, self.title, self.width - 2 * pad)
        d.text((pad, 2), self._title, fill=TEXT, font=self.font)
        d.text((pad, 2 + h), f"t = {s.time:5.2f} s   {s.phase.replace('_', ' ')}", fill=TEXT,
               font=self.font)
        if s.note:
            d.text((self.width - pad - d.textlength(s.note, font=self.font), 2 + h), s.note,
                   fill=PEAK, font=self.font)
        self._bar(d, 2 + 2 * h, "lin acc", s.lin_acc, s.peak_lin_acc, "m/s^2", self.limits["lin_acc"])
        self._bar(d, 2 + 3 * h, "ang acc", s.ang_acc, s.peak_ang_acc, "rad/s^2", self.limits["ang_acc"])
        y = 2 + 4 * h
        x = pad
        d.text((x, y), "feet", fill=DIM, font=self.font)
        x += int(d.textlength("feet  ", font=self.font))
        r = max(h // 3, 3)
        for leg, on in zip(LEGS, s.contacts):
            d.ellipse((x, y + h // 2 - r, x + 2 * r, y + h // 2 + r),
                      fill=CONTACT_ON if on else CONTACT_OFF)
            d.text((x + 2 * r + 3, y), leg.upper(), fill=TEXT if on else DIM, font=self.font)
            x += 2 * r + int(d.textlength(" RR   ", font=self.font))
        return np.asarray(img)

    def _fit(self, d, text: str, width: int) -> str:
        """text, cut from the left (a checkpoint path's end says most) to fit width px."""
        if d.textlength(text, font=self.font) <= width:
            return text
        while text and d.textlength("..." + text, font=self.font) > width:
            text = text[1:]
        return "..." + text

    def _bar(self, d, y, label, now, peak, unit, limits):
        """A bar of `now` on a scale to the abort threshold, the limit as a tick, the
        episode peak as a marker; the numbers beside it."""
        limit, abort = limits
        pad, h = 8, self.line
        x0 = pad + int(d.textlength("ang acc  ", font=self.font))
        text = f"{now:5.2f}  peak {peak:5.2f} / limit {limit:g} {unit}"
        x1 = self.width - pad - int(d.textlength(text + "  ", font=self.font))
        top, bot = y + h // 4, y + h - h // 4
        d.text((pad, y), label, fill=DIM, font=self.font)
        if x1 > x0 + 10:
            def at(v):
                return x0 + int(min(max(v / abort, 0.0), 1.0) * (x1 - x0))

            d.rectangle((x0, top, x1, bot), outline=CONTACT_OFF)
            d.rectangle((x0, top, at(now), bot), fill=OVER if now > limit else BAR)
            d.line((at(limit), top - 3, at(limit), bot + 3), fill=OVER, width=2)
            d.line((at(peak), top - 2, at(peak), bot + 2), fill=PEAK, width=2)
        d.text((self.width - pad - d.textlength(text, font=self.font), y), text,
               fill=OVER if peak > limit else TEXT, font=self.font)
