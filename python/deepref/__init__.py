"""deepref: deep OpenEXR images with 8x8 subpixel masks, from Python.

The deepref C++ library (read, write, flatten, merge, hold out, compare, validate,
render) with numpy views of its data. Built by deepref's CMake (python/); see the
README's "Python" section.

    import deepref
    image = deepref.read("render.deep.exr")
    rgba = deepref.flatten(image)            # float32 (height, width, 4), premultiplied
    samples = image.pixel(10, 20)            # structured view: z, zback, r, g, b, a, mask, flags

Errors are Python exceptions carrying the library's message: deepref.Error and its
subclasses ReadError (MissingFileError is also a FileNotFoundError), WriteError,
ImageError, RenderError; TypeError / ValueError / IndexError for bad arguments.
"""

import re as _re
import sys as _sys
import warnings as _warnings

from ._deepref import (  # noqa: F401  (the public API)
    SAMPLE_DTYPE,
    DeepImage,
    Error,
    ImageError,
    MissingFileError,
    ReadError,
    RenderError,
    WriteError,
    __version__,
    diff,
    flatten,
    flatten_pixel,
    holdout,
    merge,
    read,
    read_flat,
    testcase,
    testcase_names,
    to_legacy,
    validate,
)
from . import _deepref

__all__ = [
    "SAMPLE_DTYPE", "DeepImage", "Error", "ImageError", "MissingFileError", "ReadError", "RenderError",
    "WriteError", "diff", "flatten", "flatten_pixel", "holdout", "merge", "read", "read_flat", "render",
    "testcase", "testcase_names", "to_legacy", "validate",
]

_TILES = _re.compile(r"\((\d+)/(\d+) tiles\)")


class _TextBar:
    """A one-line progress bar on stderr, tqdm-style, used when tqdm is not installed."""

    def __init__(self, stream=None):
        self.stream = stream or _sys.stderr
        self.shown = False

    def __call__(self, line):
        m = _TILES.search(line)
        if not m:
            return
        done, total = int(m.group(1)), int(m.group(2))
        width = 30
        filled = width * done // max(total, 1)
        self.stream.write("\rrender |%s%s| %d/%d tiles" % ("#" * filled, "-" * (width - filled), done, total))
        self.stream.flush()
        self.shown = True

    def close(self):
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


class _TqdmBar:
    def __init__(self, tqdm):
        self.tqdm = tqdm
        self.bar = None

    def __call__(self, line):
        m = _TILES.search(line)
        if not m:
            return
        done, total = int(m.group(1)), int(m.group(2))
        if self.bar is None:
            self.bar = self.tqdm(total=total, unit="tile", desc="render")
        self.bar.update(done - self.bar.n)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _progress_bar():
    try:
        from tqdm import tqdm  # optional
    except ImportError:
        return _TextBar()
    return _TqdmBar(tqdm)


def render(scene, *, progress=None, **settings):
    """Renders a glTF scene (.gltf/.glb) or a render-settings JSON naming one, as `deepref render`.

    Writes the deep EXR (`output`, default beside the settings' outputs or SCENE.deep.exr in the
    current folder), the beauty (`beauty`, flat EXR) and the report (`report`, JSON), and with
    `legacy=PATH` the plain OpenEXR 2.0 form. No PNG preview (use `deepref render` for that).
    Settings, each overriding the settings file: resolution=(w, h) or "WxH", spp_per_cell,
    shading ("lambert", "unlit", "normals", "ids"), shade_at ("hits", "vertices"), camera
    (name or index), threads (0 = every core), seed, shutter=(open, close), max_layers,
    max_samples, cluster (False = one sample per fragment), depth_tolerance, normal_angle,
    color_tolerance, max_error (the clustering error bound; 0 = unclustered), depth_band,
    motion_segments (deformation motion blur), cull_back_faces (False = see back faces).
    The files carry the same deepref/* header attributes as `deepref render`'s.

    progress: None (quiet), a callable receiving each progress line ("render: 45% (12/27 tiles)
    ..."), or True for a progress bar on stderr (tqdm's when it is installed).

    Returns the report as a dict (the keys of `deepref render`'s report.json); its "outputs"
    entry holds the paths written. The GIL is released while the scene loads and traces;
    Ctrl-C raises KeyboardInterrupt and leaves no deep file behind. Scene warnings are also
    issued as Python warnings. Raises RenderError (bad scene or settings), WriteError,
    MissingFileError, TypeError/ValueError (bad settings), or the callback's own exception.
    """
    bar = None
    if progress is True:
        bar = progress = _progress_bar()
    elif progress is False:
        progress = None
    try:
        report = _deepref._render(scene, progress=progress, **settings)
    finally:
        if bar is not None:
            bar.close()
    for w in report.get("warnings", []):
        _warnings.warn("deepref: " + w, stacklevel=2)
    return report
