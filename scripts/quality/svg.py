"""Plain SVG plots and PNG heat maps for the quality study, written by hand (standard library only,
like scripts/make_results.py): line plots, labelled scatter plots and step curves."""
import math
import struct
import zlib

COLOURS = ["#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#17becf", "#7f7f7f", "#e377c2",
           "#bcbd22", "#393b79", "#637939", "#843c39", "#7b4173"]


def colour(i):
    return COLOURS[i % len(COLOURS)]


def _nice_ticks(lo, hi, n=5):
    if hi <= lo:
        hi = lo + 1.0
    step = 10 ** math.floor(math.log10((hi - lo) / n))
    for m in (1, 2, 2.5, 5, 10):
        if (hi - lo) / (step * m) <= n:
            step *= m
            break
    t = math.ceil(lo / step) * step
    out = []
    while t <= hi + 1e-12 * step:
        out.append(round(t, 12))
        t += step
    return out


def _fmt(v):
    if v == 0:
        return "0"
    if abs(v) >= 1000:
        return f"{v:.0f}"
    if abs(v) >= 1:
        return f"{v:g}"
    return f"{v:.3g}"


class Axes:
    """One plot panel: data -> pixel mapping, axes, ticks, labels; log axes optional (base 2 or 10)."""

    def __init__(self, parts, box, xr, yr, xlog=None, ylog=None, title="", xlabel="", ylabel="", xticks=None):
        self.parts, (self.x0, self.y0, self.x1, self.y1) = parts, box
        self.xlog, self.ylog = xlog, ylog
        self.xr = tuple(self._t(v, xlog) for v in xr)
        self.yr = tuple(self._t(v, ylog) for v in yr)
        p = parts
        p.append(f'<rect x="{self.x0}" y="{self.y0}" width="{self.x1 - self.x0}" height="{self.y1 - self.y0}" '
                 'fill="none" stroke="black"/>')
        if title:
            p.append(f'<text x="{(self.x0 + self.x1) / 2}" y="{self.y0 - 8}" text-anchor="middle" font-size="13">'
                     f'{_esc(title)}</text>')
        if xlabel:
            p.append(f'<text x="{(self.x0 + self.x1) / 2}" y="{self.y1 + 36}" text-anchor="middle">{_esc(xlabel)}</text>')
        if ylabel:
            cy = (self.y0 + self.y1) / 2
            p.append(f'<text x="{self.x0 - 52}" y="{cy}" transform="rotate(-90 {self.x0 - 52} {cy})" '
                     f'text-anchor="middle">{_esc(ylabel)}</text>')
        for v in xticks if xticks is not None else self._ticks(xr, xlog):
            x = self.px(v)
            p.append(f'<line x1="{x}" y1="{self.y1}" x2="{x}" y2="{self.y1 + 4}" stroke="black"/>')
            p.append(f'<line x1="{x}" y1="{self.y0}" x2="{x}" y2="{self.y1}" stroke="#eee"/>')
            p.append(f'<text x="{x}" y="{self.y1 + 17}" text-anchor="middle">{_fmt(v)}</text>')
        for v in self._ticks(yr, ylog):
            y = self.py(v)
            p.append(f'<line x1="{self.x0 - 4}" y1="{y}" x2="{self.x0}" y2="{y}" stroke="black"/>')
            p.append(f'<line x1="{self.x0}" y1="{y}" x2="{self.x1}" y2="{y}" stroke="#eee"/>')
            p.append(f'<text x="{self.x0 - 7}" y="{y + 4}" text-anchor="end">{_fmt(v)}</text>')

    @staticmethod
    def _t(v, log):
        return math.log(v, log) if log else v

    def _ticks(self, r, log):
        if not log:
            return _nice_ticks(*r)
        lo, hi = math.floor(math.log(r[0], log) + 1e-9), math.ceil(math.log(r[1], log) - 1e-9)
        ticks = [log ** k for k in range(lo, hi + 1) if r[0] * 0.999 <= log ** k <= r[1] * 1.001]
        if log == 10 and len(ticks) < 3:  # 1-2-5 within short log ranges
            ticks = sorted(t * m for t in [10 ** k for k in range(lo - 1, hi + 1)] for m in (1, 2, 5)
                           if r[0] * 0.999 <= t * m <= r[1] * 1.001)
        return ticks

    def px(self, v):
        t = self._t(v, self.xlog)
        return self.x0 + (self.x1 - self.x0) * (t - self.xr[0]) / (self.xr[1] - self.xr[0])

    def py(self, v):
        t = self._t(v, self.ylog)
        return self.y1 - (self.y1 - self.y0) * (t - self.yr[0]) / (self.yr[1] - self.yr[0])

    _clips = 0  # clip-path ids, unique within a process (id() is reused once a panel is freed)

    def clip(self):
        Axes._clips += 1
        cid = f"c{Axes._clips}"
        return (f'<clipPath id="{cid}"><rect x="{self.x0}" y="{self.y0}" width="{self.x1 - self.x0}" '
                f'height="{self.y1 - self.y0}"/></clipPath>', f'clip-path="url(#{cid})"')

    def line(self, pts, c, width=2, dash=None, step=False):
        if step:  # a step function: value held until the next x
            out = []
            for (xa, ya), (xb, _) in zip(pts, pts[1:]):
                out += [(xa, ya), (xb, ya)]
            pts = out + pts[-1:]
        d = " ".join(f"{self.px(x):.2f},{self.py(y):.2f}" for x, y in pts)
        clip, attr = self.clip()
        dash_attr = f' stroke-dasharray="{dash}"' if dash else ""
        self.parts.append(f'{clip}<polyline points="{d}" fill="none" stroke="{c}" stroke-width="{width}"{dash_attr} '
                          f'{attr}/>')

    def marker(self, x, y, c, shape="circle", size=4, label=None, below=False):
        X, Y = self.px(x), self.py(y)
        if shape == "circle":
            self.parts.append(f'<circle cx="{X:.2f}" cy="{Y:.2f}" r="{size}" fill="{c}"/>')
        elif shape == "star":
            pts = " ".join(f"{X + (size if k % 2 == 0 else size / 2.4) * math.sin(k * math.pi / 5):.2f},"
                           f"{Y - (size if k % 2 == 0 else size / 2.4) * math.cos(k * math.pi / 5):.2f}" for k in range(10))
            self.parts.append(f'<polygon points="{pts}" fill="{c}"/>')
        elif shape == "triangle":
            self.parts.append(f'<polygon points="{X:.2f},{Y - size:.2f} {X - size:.2f},{Y + size:.2f} '
                              f'{X + size:.2f},{Y + size:.2f}" fill="{c}"/>')
        if label:
            self.parts.append(f'<text x="{X + size + 2:.2f}" y="{Y + (2.5 * size if below else -size):.2f}" '
                              f'font-size="10" fill="{c}">'
                              f'{_esc(label)}</text>')

    def bars(self, xs, heights, width, c):
        for x, h in zip(xs, heights):
            X0, X1, Y = self.px(x - width / 2), self.px(x + width / 2), self.py(h)
            self.parts.append(f'<rect x="{X0:.2f}" y="{Y:.2f}" width="{max(0.6, X1 - X0):.2f}" '
                              f'height="{max(0.0, self.py(self.yr[0] if not self.ylog else 1) - Y):.2f}" fill="{c}"/>')

    def legend(self, entries, x=None, y=None):
        x = self.x1 + 12 if x is None else x
        y = self.y0 + 10 if y is None else y
        for i, (name, c) in enumerate(entries):
            yy = y + 17 * i
            self.parts.append(f'<line x1="{x}" y1="{yy}" x2="{x + 18}" y2="{yy}" stroke="{c}" stroke-width="3"/>')
            self.parts.append(f'<text x="{x + 24}" y="{yy + 4}">{_esc(name)}</text>')


def _esc(s):
    return str(s).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def document(width, height):
    return [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" '
            f'font-size="12">', f'<rect width="{width}" height="{height}" fill="white"/>']


def save(parts, path):
    with open(path, "w") as f:
        f.write("\n".join(parts + ["</svg>"]) + "\n")


def span(values, pad=0.05, log=False):
    lo, hi = min(values), max(values)
    if log:
        return lo / (1 + pad * 4), hi * (1 + pad * 4)
    d = (hi - lo) or abs(hi) or 1.0
    return lo - pad * d, hi + pad * d


def line_plot(path, series, title, xlabel, ylabel, xlog=2, ylog=None, xticks=None, width=720, height=420):
    """series: [(name, [(x, y), ...], dash or None)]; a point with y None is left out."""
    parts = document(width, height)
    xs = [x for _, pts, _ in series for x, y in pts if y is not None]
    ys = [y for _, pts, _ in series for x, y in pts if y is not None]
    yr = span(ys, log=bool(ylog)) if ylog else (0.0, max(ys) * 1.08)
    ax = Axes(parts, (80, 40, width - 190, height - 55), span(xs, 0.03, log=bool(xlog)) if xlog else span(xs, 0.03),
              yr, xlog, ylog, title, xlabel, ylabel, xticks)
    for i, (name, pts, dash) in enumerate(series):
        pts = [(x, y) for x, y in pts if y is not None]
        if not pts:
            continue
        ax.line(pts, colour(i), dash=dash)
        for x, y in pts:
            ax.marker(x, y, colour(i), size=3)
    ax.legend([(name, colour(i)) for i, (name, _, _) in enumerate(series)])
    save(parts, path)


def scatter_panel(parts, box, points, xlabel, ylabel, title, xlog=10, ylog=10, families=None):
    """points: [(label, x, y, family)]; one colour per family, every point labelled."""
    families = families or sorted({p[3] for p in points})
    ax = Axes(parts, box, span([p[1] for p in points], log=bool(xlog)), span([p[2] for p in points], log=bool(ylog)),
              xlog, ylog, title, xlabel, ylabel)
    for i, (label, x, y, fam) in enumerate(sorted(points, key=lambda p: p[1])):
        ax.marker(x, y, colour(families.index(fam)), size=4, label=label, below=i % 2 == 1)
    return ax, families


def write_png(path, rgb, width, height):
    """8-bit RGB PNG; rgb is a bytes-like of width * height * 3."""
    raw = b"".join(b"\0" + bytes(rgb[y * width * 3:(y + 1) * width * 3]) for y in range(height))
    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xffffffff)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
