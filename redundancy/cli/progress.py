"""Progress bars for solves: a tqdm bar that shows itself only on a terminal and only once a
solve has run for about a second; ``quiet`` hides it. Fast solves and piped output print nothing.
"""

from __future__ import annotations

import sys

__all__ = ["ProgressBar", "DELAY_S"]

#: a bar appears only after this long (s): solves quicker than that print nothing
DELAY_S = 1.0


class ProgressBar:
    """A bar on shooting iterations (or any count); callable as a scheme's ``progress``."""

    def __init__(
        self, description: str, *, total: int | None = None, quiet: bool = False, unit: str = "it", stream=None
    ) -> None:
        from tqdm import tqdm

        stream = sys.stderr if stream is None else stream
        isatty = getattr(stream, "isatty", None)
        self.enabled = not quiet and bool(isatty and isatty())
        self.bar = tqdm(
            total=total, desc=description, unit=unit, delay=DELAY_S, leave=False, file=stream, disable=not self.enabled
        )
        self.figure = "|lambda(t1)|"  #: what the number shown is (the shooting's residual)

    def __call__(self, iteration: int, residual: float) -> None:
        """progress(iteration, residual): one more iteration, and its figure (``figure``)."""
        self.bar.update(1)
        self.bar.set_postfix_str(f"{self.figure}={residual:.2e}", refresh=False)

    def name_figure(self, figure: str) -> None:
        """Name the number the solve reports (e.g. ``max|dJ/dz|`` for ``direct``)."""
        self.figure = figure

    def at(self, count: int, description: str | None = None) -> None:
        """Show ``count`` done (of ``total``), with a new description if given."""
        if description is not None:
            self.describe(description)
        self.bar.update(count - self.bar.n)

    def describe(self, description: str) -> None:
        self.bar.set_description_str(description, refresh=False)

    def close(self) -> None:
        self.bar.close()

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
