"""Whole-process cost of ``eorinfer fit`` on a measured spectrum against a plain dynesty script.

Both run as separate processes on the bundled EDGES-like spectrum
(``eorinfer/data/synthetic_edges_like.csv``, the layout of the EDGES 2018 figure-1 release:
112 unflagged channels of 51-98.6 MHz, no sigma column), fitted with the same model: a
flattened-Gaussian trough, the five-term linearised EDGES physical foreground integrated out
analytically under normal priors (centred on the weighted least-squares fit, 1000 standard
errors wide), a fitted noise level sigma0 / sqrt(weight), dynesty static nested sampling
(400 live points, multi-ellipsoid bound, rwalk, dlogz 0.1, seed 42):

- ``python -m eorinfer fit models/measured_example.toml --no-plots --set sampler.name=dynesty
  --set sampler.dynesty.nlive=400`` (results, verdicts and tables as the package writes them);
- a script written as a user would (numpy + dynesty, the likelihood by solve and slogdet per
  call) that saves its weighted samples with ``numpy.savez``.

For each: process CPU time (user + system of the child, from ``resource.getrusage``), the
likelihood calls it reports, CPU per call and the ratio package / plain (target <= 1.2).
Before that, the time of a refused configuration (one misspelt key) against
``python -c "import numpy"`` (target: under 0.5 s on an idle machine).

    python benchmarks/bench_fit_process.py [--nlive 400] [--repeat 1] [--skip-refusal]
"""

from __future__ import annotations

import argparse
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "eorinfer" / "data" / "synthetic_edges_like.csv"
CONFIG = ROOT / "models" / "measured_example.toml"

PLAIN = r'''
import sys
import numpy as np
import dynesty

path, out, nlive, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
freq, weight, tsky = np.genfromtxt(path, delimiter=",", skip_header=2, usecols=(0, 1, 2)).T
keep = (weight > 0) & (freq >= 51.0) & (freq <= 99.0)
freq, weight, tsky = freq[keep], weight[keep], tsky[keep]

# linearised EDGES physical foreground, x = nu / 75 MHz, beta = -2.5
x = freq / 75.0
lx = np.log(x)
basis = np.column_stack([x**-2.5, x**-2.5 * lx, x**-2.5 * lx**2, x**-4.5, x**-2.0])

# noise level from fourth differences, for the widths of the foreground priors
d4 = np.array([1.0, -4.0, 6.0, -4.0, 1.0])
d = np.convolve(tsky, d4, mode="valid")
var = np.convolve(1.0 / weight, d4**2, mode="valid")
sigma0 = 1.4826 * np.median(np.abs(d) / np.sqrt(var))
sw = np.sqrt(weight) / sigma0
coef, *_ = np.linalg.lstsq(basis * sw[:, None], tsky * sw, rcond=None)
cov = np.linalg.inv((basis * sw[:, None]).T @ (basis * sw[:, None]))
prior_sd = 1000.0 * np.sqrt(np.diag(cov))
cinv = np.diag(1.0 / prior_sd**2)
norm = -0.5 * len(coef) * np.log(2 * np.pi) - np.sum(np.log(prior_sd))
n = freq.size


def trough_k(a_mk, nu0, w, tau):
    b = 4.0 * (freq - nu0) ** 2 / w**2 * np.log(-np.log((1.0 + np.exp(-tau)) / 2.0) / tau)
    return -1e-3 * a_mk * (1.0 - np.exp(-tau * np.exp(b))) / (1.0 - np.exp(-tau))


def loglike(theta):
    a_mk, nu0, w, tau, s0 = theta
    r = tsky - trough_k(a_mk, nu0, w, tau) - basis @ coef
    ninv = weight / s0**2
    prec = basis.T @ (basis * ninv[:, None]) + cinv
    b = basis.T @ (ninv * r)
    _, logdet = np.linalg.slogdet(prec)
    quad = r @ (ninv * r) - b @ np.linalg.solve(prec, b)
    return (norm - 0.5 * n * np.log(2 * np.pi) + 0.5 * np.sum(np.log(ninv))
            - 0.5 * logdet + 0.5 * len(coef) * np.log(2 * np.pi) - 0.5 * quad)


def prior_transform(u):
    return np.array([1500.0 * u[0], 60.0 + 35.0 * u[1], 4.0 + 36.0 * u[2],
                     0.5 + 14.5 * u[3], 10.0 ** (-4.0 + 4.0 * u[4])])


sampler = dynesty.NestedSampler(loglike, prior_transform, 5, nlive=nlive, bound="multi",
                                sample="rwalk", rstate=np.random.default_rng(seed))
sampler.run_nested(dlogz=0.1, print_progress=False)
res = sampler.results
np.savez(out, samples=res.samples, weights=np.exp(res.logwt - res.logz[-1]),
         logl=res.logl, logz=res.logz[-1], logzerr=res.logzerr[-1])
print(f"{int(np.sum(res.ncall))} likelihood calls, ln Z = {res.logz[-1]:.2f} +- "
      f"{res.logzerr[-1]:.2f}, {res.niter} iterations")
'''


def child_cpu(cmd: list[str], cwd: Path) -> tuple[float, float, str]:
    """(CPU s, wall s, stdout + stderr) of one child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    text = proc.stdout + proc.stderr
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{text}")
    return cpu, wall, text


def calls_of(text: str) -> tuple[int, str]:
    """The likelihood calls a run reports and its ln Z, from its last line with both.

    (``eorinfer fit`` also prints progress lines "N likelihood calls" during the run.)
    """
    for line in reversed(text.splitlines()):
        m = re.search(r"(\d+) likelihood calls", line)
        z = re.search(r"ln Z = (\S+ \+- \S+)", line)
        if m is not None and z is not None:
            return int(m.group(1)), z.group(1).rstrip(",")
    raise SystemExit(f"no call count and ln Z in:\n{text}")


def refusal(work: Path, repeat: int = 5) -> None:
    """Best-of wall and CPU of a refused configuration against importing numpy."""
    bad = work / "bad.toml"
    bad.write_text('[sampler]\nnmae = "dynesty"\n')
    rows = {"python -c 'import numpy'": [sys.executable, "-c", "import numpy"],
            "eorinfer fit bad.toml (refused)": [sys.executable, "-m", "eorinfer", "fit",
                                                str(bad)]}
    print(f"refusal of a misspelt key (best of {repeat})")
    for label, cmd in rows.items():
        best = min((child_cpu_rc(cmd, work) for _ in range(repeat)), key=lambda r: r[1])
        print(f"  {label:34s} wall {best[1]:6.2f} s   CPU {best[0]:6.2f} s")


def child_cpu_rc(cmd: list[str], cwd: Path) -> tuple[float, float]:
    """Like :func:`child_cpu` for a command that may exit non-zero (a refusal)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--nlive", type=int, default=400)
    ap.add_argument("--seed", type=int, default=42)
    ap.add_argument("--skip-refusal", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_fit_process_") as tmp:
        work = Path(tmp)
        if not args.skip_refusal:
            refusal(work)
        script = work / "plain_dynesty.py"
        script.write_text(PLAIN)
        plain = child_cpu([sys.executable, str(script), str(DATA), str(work / "plain.npz"),
                           str(args.nlive), str(args.seed)], work)
        pkg = child_cpu([sys.executable, "-m", "eorinfer", "fit", str(CONFIG), "--no-plots",
                         "--out", str(work / "fit"), "--set", "sampler.name=dynesty", "--set",
                         f"sampler.dynesty.nlive={args.nlive}", "--set",
                         f"sampler.seed={args.seed}"], ROOT)
    print(f"EDGES-like spectrum, dynesty nlive {args.nlive} (rwalk, multi, dlogz 0.1), "
          "whole processes, CPU = user + system")
    per = {}
    for label, (cpu, wall, text) in (("plain dynesty script", plain),
                                     ("eorinfer fit --no-plots", pkg)):
        n, lnz = calls_of(text)
        per[label] = cpu / n
        print(f"  {label:24s} CPU {cpu:7.2f} s   wall {wall:7.2f} s   {n:7d} calls   "
              f"{1e6 * cpu / n:7.1f} us CPU per call   ln Z = {lnz}")
    ratio = per["eorinfer fit --no-plots"] / per["plain dynesty script"]
    print(f"  ratio eorinfer / plain, CPU per likelihood call: {ratio:.2f}x (target <= 1.2x)")


if __name__ == "__main__":
    main()
