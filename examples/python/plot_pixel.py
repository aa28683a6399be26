"""Plots one deep pixel's samples: depth on x, alpha on y (a volume is a segment
from Z to ZBack, a point a dot, each in its own colour), and below, each sample's
8x8 subpixel mask as a small image (top row of the pixel first), then the pixel
flattened per subpixel. Writes a PNG (matplotlib's Agg backend, no display).

usage: plot_pixel.py FILE.exr X Y -o OUT.png     (X, Y: absolute pixel, y down)
       plot_pixel.py --testcase overlapB 0 0 -o OUT.png
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import deepref  # noqa: E402


def mask_image(bits):
    """uint64 mask -> 8x8 array, row 0 = top of the pixel (bit = sy*8 + sx, sy from the bottom).
    An empty mask (0) covers every subpixel."""
    bits = int(bits)
    if bits == 0:
        return np.ones((8, 8))
    return np.array([[(bits >> ((7 - row) * 8 + sx)) & 1 for sx in range(8)] for row in range(8)], dtype=float)


def straight_colour(s):
    a = float(s["a"])
    rgb = np.array([s["r"], s["g"], s["b"]], dtype=float) / a if a > 0 else np.zeros(3)
    return np.clip(rgb, 0, 1)


def plot(image, x, y, out):
    px = image.pixel(x, y)
    order = np.argsort(px["z"], kind="stable")
    n = len(px)
    fig = plt.figure(figsize=(max(6, 1.4 * (n + 1)), 6))
    grid = fig.add_gridspec(2, max(n + 1, 2), height_ratios=[2, 1])
    ax = fig.add_subplot(grid[0, :])
    for k, i in enumerate(order):
        s = px[i]
        c = straight_colour(s)
        if s["zback"] > s["z"]:
            ax.plot([s["z"], s["zback"]], [s["a"], s["a"]], color=c, linewidth=4, solid_capstyle="butt")
        else:
            ax.plot([s["z"]], [s["a"]], "o", color=c, markersize=9, markeredgecolor="k")
        ax.annotate(str(k), (s["z"], s["a"]), textcoords="offset points", xytext=(4, 6))
    ax.set_xlabel("depth (Z to ZBack)")
    ax.set_ylabel("alpha")
    ax.set_ylim(-0.05, 1.1)
    flat = deepref.flatten_pixel(px)
    ax.set_title("pixel (%d, %d): %d samples, flattened RGBA (%.3f, %.3f, %.3f, %.3f)" % ((x, y, n) + tuple(flat)))
    for k, i in enumerate(order):
        m = fig.add_subplot(grid[1, k])
        m.imshow(mask_image(px[i]["mask"])[..., None] * straight_colour(px[i]), interpolation="nearest",
                 vmin=0, vmax=1)
        m.set_title("%d: flags 0x%x" % (k, int(px[i]["flags"])), fontsize=8)
        m.set_xticks([])
        m.set_yticks([])
    # The whole pixel flattened subpixel by subpixel (as `deepref flatten --subpixels`).
    one = deepref.DeepImage.from_arrays(np.array([[n]]), px)
    sub = deepref.flatten(one, subpixels=True)
    m = fig.add_subplot(grid[1, n])
    m.imshow(np.clip(sub[..., :3], 0, 1), interpolation="nearest")
    m.set_title("flattened per subpixel", fontsize=8)
    m.set_xticks([])
    m.set_yticks([])
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("file", help="deep EXR file, or a case name with --testcase")
    p.add_argument("x", type=int)
    p.add_argument("y", type=int)
    p.add_argument("-o", "--output", required=True, help="PNG to write")
    p.add_argument("--testcase", action="store_true", help="FILE names a contract case (deepref.testcase)")
    args = p.parse_args()
    image = deepref.testcase(args.file) if args.testcase else deepref.read(args.file)
    plot(image, args.x, args.y, args.output)
    print("wrote", args.output)


if __name__ == "__main__":
    main()
