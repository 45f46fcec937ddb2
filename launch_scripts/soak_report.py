#!/usr/bin/env python3
"""Per-minute table and plot of a soak run (hosts_soak.sh): reads OUT/rss.csv,
OUT/ground.csv (the ground monitor's diagnostics) and OUT/soak.json (the
experiment), writes OUT/soak.csv and OUT/soak.svg, prints the summary.

    soak_report.py OUT
"""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path


def diagnostics(path: Path) -> list[tuple[float, dict]]:
    rows = []
    if not path.exists():
        return rows
    for line in path.read_text().splitlines():
        parts = line.split(',', 4)
        if parts[0] != 'diag' or len(parts) < 5 or 'control' not in parts[3]:
            continue
        kv = dict(x.split('=', 1) for x in parts[4].split(';') if '=' in x)
        rows.append((float(parts[1]), kv))
    return rows


def at(diag, t):
    """The last diagnostics at or before wall time t."""
    best = None
    for ti, kv in diag:
        if ti <= t:
            best = kv
        else:
            break
    return best


def num(kv, key):
    try:
        return float(kv[key]) if kv else math.nan
    except (KeyError, ValueError):
        return math.nan


def svg(path: Path, rows: list[dict]):
    w, h, pad = 720, 420, 50
    xs = [r['minute'] for r in rows]
    xmax = max(xs) or 1

    def panel(y0, ph, series, label):
        vals = [v for _, key, _ in series for r in rows if math.isfinite(r[key]) for v in [r[key]]]
        if not vals:
            return ''
        lo, hi = min(vals), max(vals)
        if hi - lo < 1e-9:
            hi = lo + 1
        s = [f'<text x="{pad}" y="{y0 - 6}" font-size="12">{label} ({lo:.4g} .. {hi:.4g})</text>',
             f'<rect x="{pad}" y="{y0}" width="{w - 2 * pad}" height="{ph}" fill="none" stroke="#999"/>']
        for name, key, color in series:
            pts = ' '.join(
                f'{pad + (r["minute"] / xmax) * (w - 2 * pad):.1f},{y0 + ph - (r[key] - lo) / (hi - lo) * ph:.1f}'
                for r in rows if math.isfinite(r[key]))
            s.append(f'<polyline points="{pts}" fill="none" stroke="{color}" stroke-width="1.5"/>')
            s.append(f'<text x="{w - pad - 150}" y="{y0 + 14 + 14 * [x[0] for x in series].index(name)}" '
                     f'font-size="11" fill="{color}">{name}</text>')
        return '\n'.join(s)

    body = [panel(30, 150, [('controller RSS MiB', 'ctl_rss_mib', '#c00'), ('sim RSS MiB', 'sim_rss_mib', '#00c')],
                  'RSS, MiB'),
            panel(230, 150, [('tracking IAE per minute', 'iae_minute', '#080')], 'tracking IAE per minute, °/s·s'),
            f'<text x="{w / 2 - 30}" y="{h - 8}" font-size="12">minute</text>']
    path.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}">\n' + '\n'.join(body)
                    + '\n</svg>\n')


def main() -> int:
    out = Path(sys.argv[1])
    rss = list(csv.DictReader(open(out / 'rss.csv')))
    diag = diagnostics(out / 'ground.csv')
    windows = []
    if (out / 'soak.json').exists():
        d = json.loads((out / 'soak.json').read_text())
        windows = d['runs'][0]['experiments']['azimuth']['tracking_iae_windows']
    rows, prev = [], None
    for r in rss:
        m = int(r['minute'])
        kv = at(diag, float(r['wall_s']))
        iae = sum(windows[(m - 1) * 6:m * 6]) if m >= 1 and len(windows) >= m * 6 else math.nan
        row = {
            'minute': m,
            'ctl_rss_mib': float(r['ctl_rss_kb']) / 1024, 'ctl_anon_mib': float(r['ctl_anon_kb']) / 1024,
            'sim_rss_mib': float(r['sim_rss_kb']) / 1024, 'sim_anon_mib': float(r['sim_anon_kb']) / 1024,
            'loop_p50_us': num(kv, 'loop_period_p50_s') * 1e6, 'loop_p99_us': num(kv, 'loop_period_p99_s') * 1e6,
            'loop_max_us': num(kv, 'loop_period_max_s') * 1e6,
            'deadline_misses': num(kv, 'deadline_misses') - (num(prev, 'deadline_misses') if prev else 0),
            'late_samples': num(kv, 'late_samples') - (num(prev, 'late_samples') if prev else 0),
            'stale_steps': num(kv, 'stale_steps') - (num(prev, 'stale_steps') if prev else 0),
            'iae_minute': iae,
            'load1': float(r.get('load1') or 'nan'),
        }
        rows.append(row)
        prev = kv
    keys = list(rows[0].keys())
    with open(out / 'soak.csv', 'w', newline='') as f:
        wr = csv.writer(f)
        wr.writerow(keys)
        for r in rows:
            wr.writerow([r[k] if k == 'minute' else f'{r[k]:.6g}' for k in keys])
    svg(out / 'soak.svg', rows)
    print('minute  ctl RSS MiB  sim RSS MiB  p99 us  misses  late  stale  IAE/min  load1')
    for r in rows:
        if r['minute'] in (0, 1, 5, 10, 15, 20, 25, 30) or r is rows[-1]:
            print(f'{r["minute"]:6d}  {r["ctl_rss_mib"]:10.2f}  {r["sim_rss_mib"]:10.2f}  {r["loop_p99_us"]:6.0f}  '
                  f'{r["deadline_misses"]:6.0f}  {r["late_samples"]:4.0f}  {r["stale_steps"]:5.0f}  {r["iae_minute"]:.3f}  {r["load1"]:.2f}')
    by = {r['minute']: r for r in rows}
    last = rows[-1]['minute']
    if last >= 20 and (last - 20) in by:
        a, b = by[last - 20], by[last]
        print(f'RSS growth over the last 20 minutes: controller {b["ctl_rss_mib"] - a["ctl_rss_mib"]:+.2f} MiB, '
              f'simulator {b["sim_rss_mib"] - a["sim_rss_mib"]:+.2f} MiB')
    if windows:
        s = sorted(windows)
        print(f'tracking IAE per 10 s window: first {windows[0]:.3f}, median {s[len(s) // 2]:.3f}, '
              f'max {max(windows):.3f}, last {windows[-1]:.3f} over {len(windows)} windows')
    print(f'table: {out / "soak.csv"}, plot: {out / "soak.svg"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
