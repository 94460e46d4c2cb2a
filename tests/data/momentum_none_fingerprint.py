"""Writes momentum_none_fingerprint.json: SHA-256 of the output table (every column but utc) of
two 20 000-s runs, orbit I solar and orbit II orbital, with the default Params.  Run from the
repository at commit 6cb1e33 (before Params.momentum existed in the kernels) it gives the
fingerprint that tests/test_momentum.py holds momentum="none" to, bit for bit:
    PYTHONPATH=. python tests/data/momentum_none_fingerprint.py > tests/data/momentum_none_fingerprint.json
"""
import hashlib
import json

import numpy as np

from workbench import preset, simulate

out = {}
for orb, mode in [("I", "solar"), ("II", "orbital")]:
    r = simulate(preset(orb, mode, duration_s=20000.0))
    arr = np.ascontiguousarray(r.df.drop(columns=["utc"]).to_numpy())
    out[f"{orb}-{mode}"] = {"sha256": hashlib.sha256(arr.tobytes()).hexdigest(), "rows": int(arr.shape[0]),
                            "H_end_Nms": float(r.df.H_norm_Nms.iloc[-1]), "b_max_m_s2": float(r.df.b_norm_m_s2.max())}
print(json.dumps(out, indent=1))
