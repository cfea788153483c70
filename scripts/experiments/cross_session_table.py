"""Tables of the cross-session protocol from the eval reports in a folder (stdlib only)."""
import json, pathlib, re, sys
from collections import defaultdict

out = pathlib.Path(sys.argv[1])
rows = defaultdict(lambda: defaultdict(list))  # (protocol, wearer) -> adapt -> [reports]
for p in sorted(out.glob("*.json")):
    m = re.match(r"(unibo_d1|unibo_d12|myo)_(.+?)_(day\d|Test\d)\.([\w+]+)\.json", p.name)
    if not m:
        continue
    proto, wearer, _, adapt = m.groups()
    rows[(proto, wearer)][adapt].append(json.loads(p.read_text()))
order = ["none", "unsupervised", "labelled1", "labelled1+unsupervised"]
found = {a for levels in rows.values() for a in levels}
adapts = [a for a in order if a in found] + sorted(found - set(order))
for proto in ["unibo_d1", "unibo_d12", "myo"]:
    keys = sorted(k for k in rows if k[0] == proto)
    if not keys:
        continue
    print(f"\n### {proto}: mean window accuracy over later sessions (%)\n")
    print("| wearer | " + " | ".join(adapts) + " | error at 0 → 10 % rejected (none) |")
    print("|---|" + "---|" * (len(adapts) + 1))
    means = defaultdict(list)
    errs = []
    for k in keys:
        cells = []
        for a in adapts:
            rs = rows[k][a]
            v = 100 * sum(r["accuracy_window"] for r in rs) / len(rs) if rs else float("nan")
            means[a].append(v)
            cells.append(f"{v:.1f}")
        rs = rows[k]["none"]
        e0 = 100 * sum(r["rejection_curve"][0]["error_accepted"] for r in rs) / len(rs)
        e10 = 100 * sum(r["rejection_curve"][2]["error_accepted"] for r in rs) / len(rs)
        errs.append((e0, e10))
        print(f"| {k[1]} | " + " | ".join(cells) + f" | {e0:.1f} → {e10:.1f} |")
    e0 = sum(e for e, _ in errs) / len(errs)
    e10 = sum(e for _, e in errs) / len(errs)
    print("| **mean** | " + " | ".join(f"**{sum(v)/len(v):.1f}**" for v in means.values()) + f" | {e0:.1f} → {e10:.1f} |")
