# %% [markdown]
# # Reproduce the paper and read the report
#
# `kneewalker reproduce` (or `kneewalker.study.reproduce`) reruns the paper's study. Here the same pipeline
# runs reduced (`QUICK`: 2 and 3 steps, three ankle limits), so that the tutorial takes seconds; the full
# study is the default.

# %%
import json
import tempfile
from pathlib import Path

from kneewalker.study.paper import QUICK, reproduce

out = Path(tempfile.mkdtemp())
results = reproduce(out, QUICK, html=False, workers=1)
print(sorted(p.name for p in out.iterdir())[:8], "...")

# %% [markdown]
# Every claim of the paper is judged *agrees*, *differs* or *not tested*, by a rule stored beside it.

# %%
for claim in results["claims"]:
    print(f"[{claim['verdict']:>10}] {claim['experiment']}: {claim['claim']}\n             ours: {claim['ours']}")

# %% [markdown]
# The report is markdown, generated from `results.json` alone; its first lines:

# %%
print("\n".join((out / "report.md").read_text().splitlines()[:12]))

# %% [markdown]
# `results.json` holds every number of the report: here, each controller's unlimited peak ankle torque and
# its ankle threshold for one step.

# %%
data = json.loads((out / "results.json").read_text())
for c, peak in data["ankle"]["peak"].items():
    one = data["ankle"]["thresholds"][c]["one_step"]
    print(f"{c.upper()}: peak {peak:.1f} N m, one step walks from {one['walks_at']:.1f} N m")
