"""A live meshcat view of a result: a meshcat server in a child process, the scene sent to it,
the animation playing in every browser that opens the URL (meshcat's controls pause, scrub and
replay it)."""

from __future__ import annotations

import contextlib
import io
import time

__all__ = ["LiveView"]


class LiveView:
    """Start a meshcat server and show ``result`` in it; use as a context manager, or call
    :meth:`close`. ``url`` is the page to open."""

    def __init__(
        self, result, *, geometry: str = "visual", playback_s: float | None = None, repetitions: int = 1
    ) -> None:
        import meshcat

        from .meshcat_scene import MeshcatScene

        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL: we say it
            self.vis = meshcat.Visualizer()
        self._proc = self.vis.window.server_proc
        try:
            self.scene = MeshcatScene(self.vis, result, geometry=geometry, playback_s=playback_s)
            self.scene.draw()
            self.scene.play(repetitions=repetitions)
        except BaseException:
            self.close()
            raise

    @property
    def url(self) -> str:
        return self.vis.url()

    def wait(self, *, duration_s: float | None = None) -> None:
        """Keep serving for ``duration_s`` seconds, or until interrupted (Ctrl-C) if None."""
        if duration_s is None:
            while self._proc.poll() is None:
                time.sleep(0.5)
        else:
            deadline = time.monotonic() + max(duration_s, 0.0)
            while self._proc.poll() is None and time.monotonic() < deadline:
                time.sleep(min(0.1, max(deadline - time.monotonic(), 0.0)))

    def close(self) -> None:
        """Stop the server (the child process this view started)."""
        proc = self._proc
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except Exception:
                proc.kill()
                proc.wait()
        with contextlib.suppress(Exception):
            self.vis.window.zmq_socket.close(linger=0)

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
