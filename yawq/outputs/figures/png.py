"""The figures as PNG bytes (the Agg canvas, optionally quantised to 256 colours) and
as a PNG file written atomically."""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def png_bytes(fig: Figure, dpi: int | None = None, palette: bool = False) -> bytes:
    """The figure as PNG (Agg, no display needed); ``palette``: 256 colours by octree
    (a third of the bytes of a line figure; flat colours exact, the anti-aliased
    edges a little coarser), from the Agg canvas's pixels: no PNG is made and read
    back in between."""
    buf = io.BytesIO()
    if not palette:
        fig.savefig(buf, format="png", dpi=dpi or fig.dpi)
        return buf.getvalue()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    if dpi is not None:
        fig.set_dpi(dpi)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()  # type: ignore[no-untyped-call]  # matplotlib: the Agg canvas is untyped
    rgba = canvas.buffer_rgba()  # type: ignore[no-untyped-call]
    img = Image.frombuffer("RGBA", (rgba.shape[1], rgba.shape[0]), rgba, "raw", "RGBA", 0, 1)
    img = img.convert("RGB").quantize(colors=256, method=Image.Quantize.FASTOCTREE)
    img.save(buf, format="png", compress_level=6)
    return buf.getvalue()


def save_png(fig: Figure, path: str | Path, inputs: list[str] | None = None) -> Path:
    """Write the PNG atomically (temporary file in the same folder, then rename)."""
    from ..atomic import atomic_outputs

    data = png_bytes(fig)
    target = Path(path)
    with atomic_outputs(inputs or []) as add:
        add(target, lambda p: p.write_bytes(data))
    return target
