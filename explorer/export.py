"""Exports of a tab: modes (JSON, CSV), equilibrium (JSON), captioned screenshots, plots.

The records come from :mod:`solver.records` (the same contract as ``ssv modes --json``:
``number``, ``frequency_hz``, ``h``, ``direction``, ``whirl``, ``axial_participation``, …;
mode shapes per node ``[u, w, theta, psi]`` and the axial DOF as real and imaginary parts,
largest translational component 1). SI units. :class:`Exporter` sends each file to the
browser as a download and keeps a server copy in the export folder.
"""

from __future__ import annotations

import csv
import io
import json
import re
import time
import zipfile
from pathlib import Path

import numpy as np

from solver.operating import OperatingPoint
from solver.records import modes_document, operating_point_record, to_jsonable

CSV_KEYS = ["number", "frequency_hz", "h", "direction", "whirl", "axial_participation"]


def modes_dict(p: OperatingPoint, shapes: bool = True) -> dict:
    return to_jsonable(modes_document(p, shapes=shapes))


def equilibrium_dict(p: OperatingPoint) -> dict:
    return to_jsonable(operating_point_record(p))


def modes_json(p: OperatingPoint) -> bytes:
    return json.dumps(modes_dict(p), indent=1).encode()


def equilibrium_json(p: OperatingPoint) -> bytes:
    return json.dumps(equilibrium_dict(p), indent=1).encode()


def modes_csv(p: OperatingPoint) -> bytes:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(CSV_KEYS + ["load_n", "speed_rad_s"])
    for d in modes_dict(p, shapes=False)["modes"]:
        w.writerow([d[k] for k in CSV_KEYS] + [p.load_n, p.speed_rad_s])
    return buf.getvalue().encode()


# ------------------------------------------------------------------ files and downloads

NOTICE_SECONDS = 4.0  # an export's notice closes itself after this
CAPTION_HEIGHT_FRACTION = 0.055  # caption strip height / image height (at least 18 px)


class Exporter:
    """Exports of the tabs: each file goes to the browser as a download and a copy to
    ``export_dir`` (absolute; the CLI prints it at start)."""

    def __init__(self, export_dir: str | Path) -> None:
        self.export_dir = Path(export_dir).expanduser().resolve()

    def save(self, name: str, data: bytes) -> Path:
        """The server copy, a time stamp in its name (an existing file is never overwritten)."""
        self.export_dir.mkdir(parents=True, exist_ok=True)
        stem, suffix = Path(name).stem, Path(name).suffix
        stamp = time.strftime("%Y%m%d-%H%M%S")
        path = self.export_dir / f"{stem}-{stamp}{suffix}"
        k = 1
        while path.exists():
            path = self.export_dir / f"{stem}-{stamp}-{k}{suffix}"
            k += 1
        path.write_bytes(data)
        return path

    def deliver(self, client, name: str, data: bytes) -> Path:
        """Save the server copy, send the file to the browser (a download, no link to
        click) and show a notice that closes itself."""
        path = self.save(name, data)
        if client is not None:
            client.send_file_download(name, data, save_immediately=True)
            client.add_notification(
                f"Downloaded {name}", f"server copy: {path}",
                auto_close_seconds=NOTICE_SECONDS, with_close_button=True,
            )  # fmt: skip
        return path


def slug(text: str) -> str:
    """File-name friendly text: ``W501D (shipped)`` -> ``w501d-shipped``."""
    return re.sub(r"[^a-z0-9.+-]+", "-", text.lower()).strip("-") or "model"


def _caption_font(size: int):
    from matplotlib import get_data_path
    from PIL import ImageFont

    return ImageFont.truetype(str(Path(get_data_path()) / "fonts/ttf/DejaVuSans.ttf"), size)


def _wrap(draw, parts: list[str], font, width: float, sep: str = " — ") -> list[str]:
    lines: list[str] = []
    for part in parts:
        if lines and draw.textlength(lines[-1] + sep + part, font=font) <= width:
            lines[-1] += sep + part
        else:
            lines.append(part)
    return lines


def captioned_png(
    img: np.ndarray, caption: str, background: tuple[int, int, int] = (250, 250, 252)
) -> bytes:
    """PNG of a render (H, W, 3|4; RGBA composited onto ``background``) with the caption
    below it, wrapped at its " — " separators."""
    from PIL import Image, ImageDraw

    rgb = np.asarray(img[..., :3], float)
    if img.shape[-1] == 4:
        a = img[..., 3:4] / 255.0
        rgb = a * rgb + (1.0 - a) * np.asarray(background, float)
    im = Image.fromarray(rgb.round().astype(np.uint8))
    size = max(12, int(CAPTION_HEIGHT_FRACTION * im.height * 0.55))
    font = _caption_font(size)
    probe = ImageDraw.Draw(im)
    lines = _wrap(probe, caption.split(" — "), font, im.width - 16)
    line_h = int(1.35 * size)
    out = Image.new("RGB", (im.width, im.height + line_h * len(lines) + 10), (255, 255, 255))
    out.paste(im, (0, 0))
    draw = ImageDraw.Draw(out)
    for i, line in enumerate(lines):
        draw.text((8, im.height + 5 + i * line_h), line, fill=(20, 20, 20), font=font)
    buf = io.BytesIO()
    out.save(buf, format="PNG")
    return buf.getvalue()


def zip_files(files: dict[str, bytes]) -> bytes:
    """One zip archive of named files (the plots)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)
    return buf.getvalue()
