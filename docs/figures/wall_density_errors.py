"""Bar chart of the wall density's largest error next to each feature, "exact" against
"smooth" and "nearest", from the lines `cargo test --release --test wall_density -- --nocapture`
prints. Usage:

    cargo test --release --test wall_density -- --nocapture | python3 docs/figures/wall_density_errors.py

writes docs/figures/wall_density_errors.png (needs matplotlib).
"""
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

LINE = re.compile(
    r"^(?P<name>[^:]+): \d+ sites; .*?exact (?P<exact>[\d.e+\- ]+) \(gradient [\d.e+\-]+\), "
    r"smooth (?P<smooth>[\d.e+\- ]+) \(gradient [\d.e+\-]+\), nearest (?P<nearest>[\d.e+\- ]+) \("
)

rows = []
for line in sys.stdin:
    m = LINE.match(line.strip())
    if m:
        worst = {k: max(float(x) for x in m[k].split()) for k in ("exact", "smooth", "nearest")}
        rows.append((m["name"], worst))
if not rows:
    sys.exit("no feature lines on stdin")
rows.sort(key=lambda r: r[0])
fig, ax = plt.subplots(figsize=(10, 5))
width = 0.27
for k, (mode, colour) in enumerate([("nearest", "#bbbbbb"), ("smooth", "#6a9fd4"), ("exact", "#d4553a")]):
    xs = [i + (k - 1) * width for i in range(len(rows))]
    ax.bar(xs, [max(r[1][mode], 1e-8) for r in rows], width, label=f'wall_density = "{mode}"', color=colour)
ax.set_yscale("log")
ax.set_ylim(1e-8, 1.0)
ax.axhline(0.005, color="black", lw=0.8, ls="--")
ax.text(len(rows) - 0.5, 0.0055, "issue bound 0.5 % rho0", ha="right", va="bottom", fontsize=8)
ax.set_xticks(range(len(rows)))
ax.set_xticklabels([r[0] for r in rows], rotation=40, ha="right", fontsize=8)
ax.set_ylabel("largest |error| / rho0, sites within h")
ax.legend(fontsize=8, loc="upper left")
fig.tight_layout()
out = Path(__file__).with_name("wall_density_errors.png")
fig.savefig(out, dpi=110)
print(f"wrote {out} ({len(rows)} features)")
