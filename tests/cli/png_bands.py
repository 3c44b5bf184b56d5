#!/usr/bin/env python3
"""Pixel statistics of a browser screenshot of a whole sartor report, for report_test.

Usage: png_bands.py SHOT.png CLEAR_RGB[:MIN] [CLEAR_RGB[:MIN] ...]

For each clear colour (a 3D canvas's 244,244,244, the plots' drawing area), finds
the bands of rows where that colour covers at least MIN pixels of the row (default
a sixth of the width: antialiased text holds neutral greys too; runs a few rows
apart are one band), the columns of the band where the colour shows in a
third of its rows, and counts the pixels of that box that are drawn: neither the
clear colour nor page white (each within 12 per channel). Also counts, per box,
"dark blue" pixels (all channels below 170, blue 25 above red: the scatter's
points and shaded male bars; text is neutral grey) and "rose" pixels (within 10
of the female histogram bar over the plot colour). Prints JSON:
{"width", "height", "bands": {"R,G,B": [{"box", "drawn", "total", "dark_blue",
"rose"}, ...]}}.
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from png_regions import decode_png  # noqa: E402

ROSE = (215, 151, 169)


def near(p, q, tol):
    return abs(p[0] - q[0]) <= tol and abs(p[1] - q[1]) <= tol and abs(p[2] - q[2]) <= tol


def main():
    path = sys.argv[1]
    width, height, ch, rows = decode_png(path)
    clears = []
    for arg in sys.argv[2:]:
        rgb, _, least = arg.partition(":")
        clears.append((tuple(int(v) for v in rgb.split(",")), int(least) if least else width // 6))
    pixels = [[tuple(r[x * ch:x * ch + 3]) for x in range(width)] for r in rows]
    out = {}
    for clear, least in clears:
        counts = [sum(1 for p in line if p == clear) for line in pixels]
        band_rows, bands = [y for y in range(height) if counts[y] >= least], []
        for y in band_rows:
            if bands and y - bands[-1][1] <= 4:
                bands[-1][1] = y
            else:
                bands.append([y, y])
        found = []
        for y0, y1 in bands:
            if y1 - y0 < 10:
                continue
            n = y1 - y0 + 1
            xs = [x for x in range(width) if sum(pixels[y][x] == clear for y in range(y0, y1 + 1)) * 3 >= n]
            if not xs:
                continue
            x0, x1 = min(xs), max(xs)
            drawn = dark_blue = rose = 0
            for y in range(y0, y1 + 1):
                for x in range(x0, x1 + 1):
                    p = pixels[y][x]
                    if near(p, clear, 12) or near(p, (255, 255, 255), 12):
                        continue
                    drawn += 1
                    dark_blue += max(p) < 170 and p[2] > p[0] + 25
                    rose += near(p, ROSE, 10)
            found.append({"box": [x0, y0, x1, y1], "drawn": drawn, "total": (x1 - x0 + 1) * n,
                          "dark_blue": dark_blue, "rose": rose})
        out[",".join(str(c) for c in clear)] = found
    print(json.dumps({"width": width, "height": height, "bands": out}))


if __name__ == "__main__":
    main()
