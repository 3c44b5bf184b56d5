#!/usr/bin/env python3
"""Pixel statistics of a browser screenshot of a sartor viewer, for view_test.

Usage: png_regions.py SHOT.png CANVAS_RGB

Decodes the PNG (8-bit RGB or RGBA, non-interlaced) with zlib alone, finds the
canvas as the rows and columns mostly of its clear colour CANVAS_RGB (e.g.
244,244,244), and prints JSON: the canvas box and, for its left and right halves,
how many pixels are drawn (differ from the clear colour by more than 12 in some
channel), and how many of those are warm (red > blue + 10) or cool (blue > red + 10).
"""
import json
import struct
import sys
import zlib


def decode_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise SystemExit(f"{path}: not a PNG")
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or colour not in (2, 6) or interlace:
                raise SystemExit(f"{path}: unsupported PNG (depth {depth}, colour {colour})")
            channels = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b = prev[i]
            c = prev[i - channels] if i >= channels else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        rows.append(line)
        prev = line
    return width, height, channels, rows


def main():
    path, clear = sys.argv[1], tuple(int(v) for v in sys.argv[2].split(","))
    width, height, ch, rows = decode_png(path)
    px = lambda x, y: tuple(rows[y][x * ch:x * ch + 3])
    # The canvas: rows and columns mostly of the clear colour (text antialiasing
    # elsewhere on the page may hit the colour too, but never most of a row).
    is_clear = [[px(x, y) == clear for x in range(width)] for y in range(height)]
    ys = [y for y in range(height) if sum(is_clear[y]) > width // 3]
    if not ys:
        print(json.dumps({"width": width, "height": height, "canvas": None}))
        return
    xs = [x for x in range(width) if sum(is_clear[y][x] for y in ys) > len(ys) // 3]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    mid = (x0 + x1) // 2
    halves = {}
    for name, lo, hi in (("left", x0, mid), ("right", mid + 1, x1)):
        drawn = warm = cool = total = 0
        for y in range(y0, y1 + 1):
            for x in range(lo, hi + 1):
                r, g, b = px(x, y)
                total += 1
                if max(abs(r - clear[0]), abs(g - clear[1]), abs(b - clear[2])) > 12:
                    drawn += 1
                    warm += r > b + 10
                    cool += b > r + 10
        halves[name] = {"drawn": drawn, "warm": warm, "cool": cool, "total": total}
    print(json.dumps({"width": width, "height": height, "canvas": [x0, y0, x1, y1], **halves}))


if __name__ == "__main__":
    main()
