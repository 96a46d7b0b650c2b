"""One self-contained HTML page of a result's animation: meshcat's static export, offline.

:class:`RecordingWindow` is a meshcat window without a server: it keeps the scene tree exactly
as meshcat's server does (meshcat's own ``SceneTree`` and command encoding) and answers
``get_scene`` with the page the server would give, so ``Visualizer(window=...).static_html()``
works with no process, port or network. The page embeds meshcat's viewer script and every
object, transform and the animation; it opens from a file, with no server.

:func:`page_html` then makes the page load deterministically: meshcat's export hands each
command to ``fetch`` of a data URL (asynchronous, in no promised order); the page applies them
synchronously, in order, before its first frame.

The page reads its URL: ``page.html?t=1.5`` (or ``#t=1.5``) pauses the animation at 1.5 s of
playback, so a link or a test can show one instant.
"""

from __future__ import annotations

import base64
import html as html_module
import re
from pathlib import Path

import meshcat
import umsgpack

from ..compat import MESHCAT_PAGE, SceneTree, find_node, walk

__all__ = [
    "RecordingWindow",
    "recording_visualizer",
    "page_html",
    "save_html",
    "notebook_view",
    "synchronous_commands",
    "SEEK_SCRIPT",
]

_VIEWER_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"

#: appended to every page: ?t=SECONDS (or #t=SECONDS) pauses the animation at that time
SEEK_SCRIPT = """<script>
(function () {
  var params = new URLSearchParams(location.search || location.hash.slice(1));
  var t = params.get("t");
  if (t === null || !isFinite(parseFloat(t))) return;
  var tries = 0;
  var id = setInterval(function () {
    tries += 1;
    var animator = viewer.animator;
    if ((animator && animator.actions.length) || tries > 500) {
      clearInterval(id);
      if (!animator || !animator.actions.length) return;
      animator.pause();
      animator.seek(parseFloat(t));
      document.title = "MeshCat t=" + t;
    }
  }, 10);
})();
</script>
"""


def _command_script(data: bytes) -> str:
    """meshcat's encoding of one drawing command in a static page."""
    return """
fetch("data:application/octet-binary;base64,{}")
    .then(res => res.arrayBuffer())
    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));
    """.format(base64.b64encode(data).decode("utf-8"))


class RecordingWindow:
    """A meshcat window that records the scene instead of sending it to a server."""

    web_url = None
    server_proc = None

    def __init__(self) -> None:
        self.tree = SceneTree()

    def send(self, command) -> None:
        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        node = find_node(self.tree, path)
        if kind == "set_transform":
            node.transform = packed
        elif kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise ValueError(f"a recorded meshcat scene cannot {kind}")

    def get_scene(self) -> str:
        """The static page, as meshcat's server builds it."""
        commands = ""
        for node in walk(self.tree):
            if node.object is not None:
                commands += _command_script(node.object)
            for p in node.properties:
                commands += _command_script(p)
            if node.transform is not None:
                commands += _command_script(node.transform)
            if node.animation is not None:
                commands += _command_script(node.animation)
        return MESHCAT_PAGE.format(mainminjs=_VIEWER_JS.read_text(), commands=commands)

    def close(self) -> None:
        pass


_FETCH = re.compile(
    r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)\s*'
    r"\.then\(res => res\.arrayBuffer\(\)\)\s*"
    r"\.then\(buffer => viewer\.handle_command_bytearray\(new Uint8Array\(buffer\)\)\);"
)
_VIEWER_LINE = 'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));'
_LOADER = (
    "function redundancyCommand(b64) { var s = atob(b64), a = new Uint8Array(s.length); "
    "for (var i = 0; i < s.length; i++) { a[i] = s.charCodeAt(i); } "
    "viewer.handle_command_bytearray(a); }"
)


def synchronous_commands(page: str) -> str:
    """meshcat's static page with its fetch()-ed commands applied synchronously, in order."""
    if _VIEWER_LINE not in page:
        raise ValueError("not a meshcat static page (meshcat changed its export?)")
    page = page.replace(_VIEWER_LINE, _VIEWER_LINE + "\n" + _LOADER, 1)
    return _FETCH.sub(lambda m: f'redundancyCommand("{m.group(1)}");', page)


def recording_visualizer() -> meshcat.Visualizer:
    """A meshcat Visualizer on a :class:`RecordingWindow`."""
    return meshcat.Visualizer(window=RecordingWindow())


def page_html(result, *, geometry: str = "visual", playback_s: float | None = None, title: str | None = None) -> str:
    """The animated scene of ``result`` as one HTML page (meshcat's ``static_html``), with
    :data:`SEEK_SCRIPT` and a title naming the scene and scheme."""
    from .figures import result_label
    from .meshcat_scene import MeshcatScene

    vis = recording_visualizer()
    scene = MeshcatScene(vis, result, geometry=geometry, playback_s=playback_s).draw()
    scene.play()
    page = synchronous_commands(vis.static_html())
    name = html_module.escape(title or f"{result.problem.name}: {result_label(result)}")
    page = page.replace("<title>MeshCat</title>", f"<title>{name}</title>", 1)
    return page.replace("</body>", SEEK_SCRIPT + "</body>", 1)


def save_html(result, path: Path, **options) -> Path:
    """Write :func:`page_html` to ``path`` whole or not at all; returns the path."""
    from ..files import write_file

    return write_file(Path(path), page_html(result, **options))


def notebook_view(result, *, height: int = 420, **options):
    """The animated scene inline in a notebook: an ``IPython.display.HTML`` iframe holding the
    page (``srcdoc``), so it needs no server and survives in the saved notebook."""
    from IPython.display import HTML

    page = page_html(result, **options)
    srcdoc = page.replace("&", "&amp;").replace('"', "&quot;")
    return HTML(
        f'<div style="height: {int(height)}px; width: 100%; overflow: hidden; resize: both">'
        f'<iframe srcdoc="{srcdoc}" style="width: 100%; height: 100%; border: none">'
        f"</iframe></div>"
    )
