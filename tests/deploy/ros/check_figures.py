#!/usr/bin/python3
"""check_figures.py PNG...: each file is a readable PNG in which robots 1-4 are drawn: at least
100 pixels of each robot's colour (plot_run.py's COLORS, solid or at the error lines' alpha 0.6
on white; a legend entry alone has about 30). Exit code 1 naming the first file that is not."""
import sys

import matplotlib.image
import numpy

TAB = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40)]  # tab:blue, orange, green, red


def main():
    for path in sys.argv[1:]:
        rgb = matplotlib.image.imread(path)[:, :, :3] * 255.0  # raises on a missing or broken PNG
        counts = []
        for c in TAB:
            shades = [numpy.array(c), 0.6 * numpy.array(c) + 0.4 * 255.0]
            counts.append(int(sum((numpy.abs(rgb - s).max(axis=2) <= 10).sum() for s in shades)))
        if min(counts) < 100:
            print("FAIL: %s: %s pixels of robots 1-4's colours: a robot is not drawn" % (path, counts))
            return 1
        print("ok: %s: %dx%d pixels, %s of robots 1-4's colours"
              % (path, rgb.shape[1], rgb.shape[0], counts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
