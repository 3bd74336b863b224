"""Write the walkthrough notebooks with nbformat.

Run ``python notebooks/make_notebooks.py`` after editing the cells below; the notebooks
only call eorinfer. Every notebook runs the full settings by default; ``EORINFER_NB_SMALL=1``
(set by CI) selects small, fast ones. The notebooks of :data:`STORED` are committed with the
outputs of one full run: ``python notebooks/make_notebooks.py --execute [NN ...]`` rewrites
them, executes them in place and stamps them with the eorinfer version that made the outputs
(the tests check the stamp); the others are committed with empty outputs.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

PARAMS = '''import os
import tempfile
from pathlib import Path

import eorinfer

# Full settings unless EORINFER_NB_SMALL=1 (CI sets it to run the notebooks quickly).
SMALL = os.environ.get("EORINFER_NB_SMALL", "0") == "1"
OUT = Path(os.environ.get("EORINFER_NB_OUT") or tempfile.mkdtemp(prefix="eorinfer_nb_"))
print(f"eorinfer {eorinfer.__version__} | small settings: {SMALL} | outputs in {OUT}")'''

DESIGN = [
    new_markdown_cell(
        "# Array design walkthrough\n\n"
        "Antenna weights per channel (Eq. fobj of Gu et al. 2023), redundant-baseline pruning "
        "and the noise factor eta_max, on the built-in default analysis (a 7 x 7 grid of "
        "dipoles; the paper's 13 x 13 LPDA grid is `models/paper_example.toml`)."),
    new_code_cell(PARAMS),
    new_code_cell(
        "from eorinfer.pipeline.defaults import default_config\n\n"
        "small = ['array.size=5', 'freqs.step_mhz=5.0', 'design.nside=8',\n"
        "         'design.theta_b_deg=30.0']\n"
        "cfg = default_config(small if SMALL else [])\n"
        "cfg.array, cfg.design.theta_b_deg, cfg.beam.element"),
    new_markdown_cell(
        "## Design the weights (fast deterministic optimiser)\n\n"
        "For every channel the complex weights of the antennas are chosen so that the "
        "station beam matches a frequency-independent target (a Gaussian of width "
        "`design.theta_b_deg`) as closely as possible: that is what removes the beam's "
        "chromaticity from the measured spectrum. The printout gives the number of antennas "
        "and how many survive redundant-baseline pruning (antennas whose baselines are all "
        "measured by others), and the worst deviation from the target outside the main lobe "
        "in dB: the more negative, the better the beam follows the target."),
    new_code_cell(
        "from eorinfer.design.element import element_beam\n"
        "from eorinfer.design.run import run_design\n\n"
        "product = run_design(cfg)\n"
        "print(product.n_antennas, 'antennas,', int(product.kept.sum()), 'kept after pruning')\n"
        "print('worst deviation outside the main lobe (dB):', product.max_dev_db.max())"),
    new_markdown_cell(
        "## eta_max and the relative noise Delta_rel for 10 days\n\n"
        "Shaping the beam costs sensitivity: the weighted sum amplifies the receiver noise by "
        "the factor eta_max(nu) >= 1. The radiometer equation then gives the relative noise "
        "of the spectrum, Delta_rel = eta_max / sqrt(dnu tau) (channel width dnu, "
        "integration time tau). The paper's numbers (eta_max ~ 2.5, 1 MHz, 10 days) give "
        "Delta_rel ~ 2.7e-6, i.e. a few mK on a sky of a few thousand K; compare the table "
        "with that."),
    new_code_cell(
        "from eorinfer.design.noise import delta_rel\n\n"
        "d_rel = delta_rel(product.eta_max, cfg.freqs.step_mhz * 1e6,\n"
        "                  cfg.observation.integration_days * 86400)\n"
        "for f, e, d in zip(product.freq_mhz, product.eta_max, d_rel):\n"
        "    print(f'{f:6.1f} MHz  eta_max = {e:.3f}  Delta_rel = {d:.2e}')"),
    new_markdown_cell(
        "## Figures: weights, beam profiles, eta_max, pruned layout\n\n"
        "What to look at: (1) the weight maps change smoothly from channel to channel (a "
        "jumpy solution would not be buildable); (2) the E- and H-plane profiles of the "
        "station beam lie on top of each other at every frequency, unlike those of the bare "
        "element; (3) eta_max is largest where the element is furthest from the target; "
        "(4) the layout shows which antennas pruning keeps."),
    new_code_cell(
        "from IPython.display import Image\n\n"
        "from eorinfer.report import design_plots\n\n"
        "design_plots.plot_weight_maps(product).savefig(OUT / 'weights.png', dpi=90)\n"
        "Image(filename=OUT / 'weights.png')"),
    new_code_cell(
        "design_plots.plot_beam_profiles(product, element_beam(cfg),\n"
        "                                theta_b_deg=cfg.design.theta_b_deg).savefig(\n"
        "    OUT / 'profiles.png', dpi=90)\n"
        "Image(filename=OUT / 'profiles.png')"),
    new_code_cell("design_plots.plot_eta_max(product).savefig(OUT / 'eta_max.png', dpi=90)\n"
                  "Image(filename=OUT / 'eta_max.png')"),
    new_code_cell("design_plots.plot_layout(product).savefig(OUT / 'layout.png', dpi=90)\n"
                  "Image(filename=OUT / 'layout.png')"),
    new_markdown_cell(
        "## Chromaticity: the element alone against the array, same sky\n\n"
        "The test that matters for a global-signal experiment: simulate the 24 h drift-scan "
        "spectrum of the same sky through the single element and through the designed "
        "array, fit each with a smooth log-polynomial foreground and look at what is left. "
        "A chromatic beam imprints spectral structure that no smooth foreground can absorb. "
        "The numbers are the residual rms in K for a degree-3 and a degree-7 fit. Compare "
        "the array with the element at the degree the inference uses (7): that residual "
        "should be smaller for the array, and ideally below the noise, Delta_rel x T (a few "
        "mK here). At degree 3 both residuals are dominated by the curvature of the sky "
        "spectrum itself, which a cubic in (ln nu, ln T) cannot follow, so that column does "
        "not measure the beam. The paper's 13 x 13 design (`models/paper_example.toml`) "
        "shows a much larger gain than this small default array."),
    new_code_cell(
        "import dataclasses\n\n"
        "from eorinfer.products.design import write_design\n"
        "from eorinfer.pipeline.run import element_config, station_config\n"
        "from eorinfer.report.pipeline_plots import chromaticity_residuals, plot_chromaticity\n"
        "from eorinfer.simulate import simulate\n\n"
        "design_path = write_design(product, OUT / 'design.nc')\n"
        "array = simulate(station_config(cfg), design=product)\n"
        "element = simulate(element_config(cfg))\n"
        "spectra = {'element': element.t_ant_k, 'array': array.t_ant_k}\n"
        "print(chromaticity_residuals(array.freq_mhz, spectra))\n"
        "plot_chromaticity(array.freq_mhz, spectra, OUT / 'chromaticity.png')"),
    new_code_cell("from IPython.display import Image\n\nImage(filename=OUT / 'chromaticity.png')"),
]

INFERENCE = [
    new_markdown_cell(
        "# Inference walkthrough\n\n"
        "Mock data (sky spectrum + tanh 21 cm signal + radiometer noise), the likelihood with "
        "the foreground marginalised analytically, both samplers, their comparison and the "
        "recovered signal. The single dipole is the beam here, so no design is needed."),
    new_code_cell(PARAMS),
    new_code_cell(
        "from eorinfer.pipeline.defaults import default_config\n\n"
        "overrides = ['beam.kind=dipole', 'sampler.progress=false']\n"
        "small = ['freqs.step_mhz=3.0', 'sky.nside=16', 'foreground.model=linlog',\n"
        "         'foreground.degree=5', 'sampler.emcee.steps=400', 'sampler.emcee.walkers=16',\n"
        "         'sampler.dynesty.nlive=60', 'sampler.dynesty.dlogz=1.0',\n"
        "         'sampler.dynesty.sample=unif']\n"
        "cfg = default_config(overrides + (small if SMALL else []))"),
    new_code_cell(
        "from eorinfer.inference import build_problem, mock_data\n\n"
        "data = mock_data(cfg)\n"
        "problem = build_problem(cfg, data)\n"
        "print('sampled parameters:', problem.priors.free_names)\n"
        "print('noise sigma (mK):', (data.sigma_k * 1e3).round(2))"),
    new_markdown_cell(
        "## Fit with emcee and dynesty\n\n"
        "emcee (an ensemble MCMC) and dynesty (nested sampling, which also gives the "
        "evidence ln Z) run on the same likelihood and the same priors. Two samplers that "
        "agree are the first check that a posterior is right; the agreement verdict "
        "(`verdicts.json`, the summary's `agreement` column) compares means, sds and the 5 % "
        "and 95 % quantiles in units of each run's own Monte Carlo errors, and an ECDF "
        "distance judged with the effective sample sizes."),
    new_code_cell(
        "from eorinfer.pipeline.fit import fit\n\n"
        "results = fit(cfg, sampler='both', outdir=OUT / 'fit', data=data)\n"
        "{name: (r.samples.shape, r.logz) for name, r in results.items()}"),
    new_code_cell(
        "from eorinfer.results.diagnostics import summarise\n\n"
        "for row in summarise(list(results.values()), data.truth):\n"
        "    print(row)"),
    new_markdown_cell(
        "**What to check before reading the numbers.** Every row carries its run's verdict "
        "(`converged`, and `convergence`: the reasons, or IMPRECISE where an ESS from the MC "
        "errors is below 400). emcee runs 4 independent ensembles: `r_hat` is between "
        "ensembles (below 1.01 to converge), the bulk and tail ESS must be >= 400, and the "
        "chain > 50 tau. dynesty's ESS is the size equivalent to its MC errors from "
        "simulated replicate runs, not the Kish ESS of its weights (which overstates the "
        "precision). The `agreement` column is the sampler-agreement verdict per parameter. "
        "A run that fails any of these says so here, in the report and in `--json`."),
    new_code_cell("import json\n"
                  "print('\\n'.join(json.loads((OUT / 'fit' / 'verdicts.json').read_text())"
                  "['lines']))"),
    new_code_cell("print((OUT / 'fit' / 'comparison.csv').read_text())"),
    new_markdown_cell(
        "**The recovered signal.** The dashed line is the injected 21 cm signal; the bands "
        "are the 95 % posterior of the 21 cm model and of T_obs - T_fg (the data minus the "
        "posterior foreground, which carries the noise). The lower panel is the data "
        "residual in units of sigma: it should scatter around 0 within +-2 with no "
        "structure."),
    new_code_cell("from IPython.display import Image\n\n"
                  "Image(filename=OUT / 'fit' / 'recovery.png')"),
    new_markdown_cell(
        "**The corner plot** shows every pair of 21 cm parameters with the injected values "
        "in red. A parameter the data do not constrain fills its prior; a banana-shaped "
        "panel is a degeneracy (two parameters trading off to give the same spectrum)."),
    new_code_cell("Image(filename=OUT / 'fit' / 'corner_dynesty.png')"),
]

COMPARE = [
    new_markdown_cell(
        "# Model comparison walkthrough\n\n"
        "dynesty evidences for signal against no signal, for tanh against a Gaussian trough, "
        "and for several foreground degrees, each over several seeds; ln Bayes factors with "
        "their scatter, and BIC/AIC alongside."),
    new_code_cell(PARAMS),
    new_code_cell(
        "from eorinfer.pipeline.defaults import default_config\n\n"
        "overrides = ['beam.kind=dipole', 'sampler.progress=false']\n"
        "small = ['freqs.step_mhz=3.0', 'sky.nside=16', 'foreground.model=linlog',\n"
        "         'foreground.degree=5', 'compare.degrees=[4, 5]',\n"
        "         \"compare.signal_models=['none', 'tanh', 'gaussian']\", 'compare.seeds=[1]',\n"
        "         'compare.sampler.dynesty.nlive=40', 'compare.sampler.dynesty.dlogz=1.0',\n"
        "         'sampler.dynesty.sample=unif']\n"
        "cfg = default_config(overrides + (small if SMALL else []))\n"
        "cfg.compare"),
    new_code_cell(
        "from eorinfer.pipeline.compare import compare_from_config\n\n"
        "out = compare_from_config(cfg, OUT / 'compare', progress=False)\n"
        "print(open(out['files']['md']).read())"),
    new_markdown_cell(
        "**Reading the table.** ln B > 0 favours the row's model over the reference (the "
        "first row); on Jeffreys' scale |ln B| < 1 is inconclusive and > 5 strong. The "
        "'scatter' column is the standard deviation of ln Z over seeds, the honest error of "
        "a nested-sampling evidence; dynesty's own error estimate is next to it. BIC and AIC "
        "penalise the number of parameters k instead of integrating over the prior: lower is "
        "better. When evidence and BIC disagree, the prior widths are doing the work."),
    new_code_cell(
        "best = max(out['rows'], key=lambda r: r['logz_mean'])\n"
        "print('highest evidence:', best['model'])"),
    new_markdown_cell(
        "**The evidences with their errors.** Each model's ln B against the reference with "
        "its error bar (the quadrature sum of both models' seed-mean errors, as in the "
        "table); grey bands are Jeffreys' scale (|ln B| < 1 inconclusive, < 2.5 weak, < 5 "
        "moderate). Each point is labelled with its ln B, error and ln Z: errors of a few "
        "tenths of a nat are narrower than the markers on this scale."),
    new_code_cell(
        "from IPython.display import Image\n\n"
        "from eorinfer.report.compare_plots import plot_compare\n"
        "from eorinfer.signal import signal_from_config\n\n"
        "model, theta = signal_from_config(cfg.signal)\n"
        "figs = plot_compare(out['files']['json'], truths=dict(zip(model.param_names, theta)))\n"
        "Image(filename=figs['evidence'])"),
    new_markdown_cell(
        "**The competing posteriors overlaid.** For every sampled 21 cm parameter, each "
        "model's posterior (first seed; a normal with its posterior mean and sd from "
        "`compare.json`) on one axis, the injected value dashed. Curves that sit on each other "
        "mean the models agree on the signal whatever their evidences; a curve that moves "
        "with the foreground degree is the foreground absorbing part of the trough."),
    new_code_cell("Image(filename=figs['posteriors'])"),
    new_markdown_cell(
        "**What the stored full run says.** On this default analysis the injected tanh "
        "signal is *not* detected: ln B(none vs tanh) is about 0 at degree 7 (inconclusive) "
        "and BIC even prefers no signal. This is not a sampler failure: with ARES's default "
        "tanh parameters the trough (about -109 mK at 67 MHz) is smooth enough for the "
        "degree-7 log-polynomial to absorb almost all of it (`models/paper_example.toml` "
        "explains this and uses a sharper heating step; the run report's 'Detectability' "
        "line measures what is left). The degree scan has its highest evidence at degree 5: "
        "fewer foreground terms absorb less of the trough. Degree 3 cannot fit the sky and is "
        "rejected; degree 8 is penalised for its extra parameter. Before reading a Bayes "
        "factor as a statement about the sky, check how much of the signal the foreground "
        "model can absorb."),
]


MEASURED_PARAMS = '''import os
import tempfile
from pathlib import Path

import eorinfer

# Full settings unless EORINFER_NB_SMALL=1 (CI sets it to re-execute this notebook quickly).
SMALL = os.environ.get("EORINFER_NB_SMALL", "0") == "1"
OUT = Path(os.environ.get("EORINFER_NB_OUT") or tempfile.mkdtemp(prefix="eorinfer_nb_"))
print(f"eorinfer {eorinfer.__version__} | small settings: {SMALL} | outputs in {OUT}")'''

MEASURED = [
    new_markdown_cell(
        "# A measured spectrum: reading it, fitting the noise, comparing models\n\n"
        "Global-signal experiments publish their sky spectra as small tables: a frequency, a "
        "sky temperature, often a weight per channel (0 where the channel was flagged, e.g. "
        "for radio-frequency interference) and rarely a noise level. This notebook takes "
        "such a table through eorinfer end to end:\n\n"
        "1. read it (header, units, weights, flagged channels);\n"
        "2. fit a smooth foreground plus an absorption trough, with the **noise level as a "
        "parameter** because the table gives none;\n"
        "3. check the fit on the data: residuals, chi^2/dof, the posterior-predictive band;\n"
        "4. ask the data, with Bayesian evidences, whether they prefer a trough, which trough "
        "shape, which foreground form, and whether the answer depends on the band.\n\n"
        "The file used here, `eorinfer/data/synthetic_edges_like.csv`, is **synthetic**, "
        "written by `python -m eorinfer.inference.synthetic` in the layout of the EDGES "
        "low-band release: 120 channels between 51 and 98.6 MHz, a non-linear EDGES "
        "'physical' foreground, a flattened-Gaussian trough of 500 mK at 78 MHz and 25 mK "
        "of white noise. Because we made it, we know the truth and can see whether the "
        "analysis recovers it. The last section explains how to run the same analysis on a "
        "published release. Everything here is also available from the command line: "
        "`python -m eorinfer fit|run|compare models/measured_example.toml`."),
    new_code_cell(MEASURED_PARAMS),
    new_markdown_cell(
        "## 1. The file\n\n"
        "A comment line, a header with units in brackets, then one row per channel. The "
        "weight column marks flagged channels with 0: their temperature is 0 or NaN and "
        "carries no information. There is no sigma column. The last column (the injected "
        "trough) is there for reference only; the reader ignores columns it does not need."),
    new_code_cell(
        "from eorinfer.inference.synthetic import SyntheticTruth, bundled_path\n\n"
        "lines = bundled_path().read_text().splitlines()\n"
        "print('\\n'.join(lines[:6] + ['...'] + lines[9:14]))\n"
        "truth = SyntheticTruth()\n"
        "truth"),
    new_markdown_cell(
        "## 2. Reading it through the `[data]` section\n\n"
        "`models/measured_example.toml` has `[data] file = ...` and `band_mhz`. The reader "
        "finds the columns by name (`Frequency`, `a: Tsky`, `Weight` are recognised), reads "
        "the units from the header and converts them exactly, drops every channel with weight "
        "0 and keeps the weights of the others (a weight w scales the inverse variance: "
        "sigma_i = sigma0 / sqrt(w_i)). With `noise.model = \"fit\"` the noise level is a "
        "parameter, and the spectrum only carries a first estimate of it (from fourth "
        "differences of T), used to set the width of the automatic foreground priors.\n\n"
        "The configuration's `[freqs]` section (the simulator's grid) does not apply: the "
        "grid is the data's, and a message says so."),
    new_code_cell(
        "from eorinfer.config import load_config\n"
        "from eorinfer.inference.measured import load_measured\n\n"
        "small = ['sampler.emcee.steps=600', 'sampler.emcee.walkers=16',\n"
        "         'sampler.dynesty.nlive=60', 'sampler.dynesty.dlogz=1.0',\n"
        "         'compare.seeds=[1]', 'compare.sampler.dynesty.nlive=60',\n"
        "         'compare.sampler.dynesty.dlogz=1.0',\n"
        "         'compare.foreground_models=[\"edges_physical\", \"linlog\"]']\n"
        "example = Path(eorinfer.__file__).parents[1] / 'models' / 'measured_example.toml'\n"
        "cfg = load_config(example, ['sampler.progress=false'] + (small if SMALL else []))\n"
        "data = load_measured(cfg, log=print)\n"
        "print(f\"{data.t_k.size} channels used, {data.meta['n_flagged']} flagged at \"\n"
        "      f\"{data.meta['flagged_mhz']} MHz\")\n"
        "print('columns:', data.meta['columns'], '| units:', data.meta['units'])\n"
        "print(f\"first noise estimate: {data.sigma_k.min() * 1e3:.1f} mK (true \"\n"
        "      f\"{truth.sigma0_k * 1e3:.0f} mK at weight 1)\")"),
    new_markdown_cell(
        "## 3. What the data look like\n\n"
        "The sky is a steep power law of a few thousand K: a 0.5 K trough is invisible on "
        "it. The lower panel subtracts a weighted least-squares fit of the five-term "
        "linearised EDGES physical foreground alone. What is left is the part of the trough "
        "that the foreground cannot absorb, plus the noise. Look for a structured residual "
        "far above the ~25 mK scatter: that is what the fit will attribute to the 21 cm "
        "signal. The foreground soaks up much of the trough, so the residual is not the "
        "trough itself: the signal must be fitted jointly with the foreground, never after "
        "subtracting it."),
    new_code_cell(
        "import matplotlib.pyplot as plt\n"
        "import numpy as np\n\n"
        "from eorinfer.inference.model import ForegroundBasis\n\n"
        "fg = ForegroundBasis(data.freq_mhz, 'edges_physical', 4, 75.0, -2.5)\n"
        "coef, _ = fg.least_squares(data.t_k, data.sigma_k)\n"
        "fig, (ax, axr) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)\n"
        "ax.plot(data.freq_mhz, data.t_k, 'k.', ms=3)\n"
        "ax.set_ylabel('T_sky [K]')\n"
        "axr.plot(data.freq_mhz, (data.t_k - fg(coef)) * 1e3, 'k.-', lw=0.6, ms=3)\n"
        "for f in data.meta['flagged_mhz']:\n"
        "    axr.axvline(f, color='tab:red', lw=0.5)\n"
        "axr.set_ylabel('T - foreground fit [mK]')\n"
        "axr.set_xlabel('frequency [MHz]')\n"
        "axr.set_title('residual of a foreground-only fit (red: flagged channels)', "
        "fontsize=9);"),
    new_markdown_cell(
        "## 4. The model and its parameters\n\n"
        "T(nu) = T_fg(nu; a) + dT_21(nu; A, nu0, w, tau) with the five-term EDGES physical "
        "foreground and the flattened Gaussian, and Gaussian noise of level sigma0_k. "
        "The foreground is linear in its five coefficients, so they are integrated out "
        "exactly (`likelihood.marginalise_foreground = true`), for every value of the noise "
        "level too: the samplers see five parameters, the four of the trough and sigma0_k. "
        "The priors of the trough are wide and uniform; sigma0_k has a log-uniform prior "
        "(scale-free: every decade equally likely a priori)."),
    new_code_cell(
        "from eorinfer.inference import build_problem\n\n"
        "problem = build_problem(cfg, data)\n"
        "print('sampled:', problem.priors.free_names)\n"
        "for name, spec in problem.resolved_priors.items():\n"
        "    if not name.startswith('a'):\n"
        "        print(f'  {name:9s} {spec}')"),
    new_markdown_cell(
        "## 5. Fit with emcee and dynesty\n\n"
        "Both samplers run on the same likelihood and priors; their agreement is checked in "
        "`comparison.csv` (difference of means in pooled sd, ratio of sd). dynesty also gives "
        "the evidence ln Z used in section 7. The printout puts each posterior mean next to "
        "the value that went into the synthetic file, in units of the posterior sd."),
    new_code_cell(
        "from eorinfer.pipeline.fit import fit\n\n"
        "results = fit(cfg, sampler='both', outdir=OUT / 'fit', force=True)\n"
        "true = {**truth.signal, 'sigma0_k': truth.sigma0_k}\n"
        "for name, r in results.items():\n"
        "    mean = dict(zip(r.param_names, r.mean()))\n"
        "    sd = dict(zip(r.param_names, r.std()))\n"
        "    print(name, '| ln Z =', round(r.logz, 2) if np.isfinite(r.logz) else '-')\n"
        "    for p in r.param_names:\n"
        "        print(f'  {p:9s} {mean[p]:9.4g} +- {sd[p]:.3g}   true {true[p]:g}   '\n"
        "              f'({(mean[p] - true[p]) / sd[p]:+.1f} sd)')"),
    new_code_cell("print((OUT / 'fit' / 'comparison.csv').read_text())"),
    new_markdown_cell(
        "**Reading the corner plot.** Each panel is a two-parameter marginal posterior; the "
        "diagonal shows each parameter alone with its 16/50/84 % quantiles. The trough depth "
        "A and the flattening tau are correlated (a deeper, flatter trough looks like a "
        "shallower, rounder one once the foreground has absorbed the wings); nu0 and w are "
        "sharply determined. sigma0_k (shown as log10, as its prior is log-uniform) is "
        "nearly independent of the trough: the noise level is set by the channel-to-channel "
        "scatter, the trough by the broad shape."),
    new_code_cell("from IPython.display import Image\n\n"
                  "Image(filename=OUT / 'fit' / 'corner_dynesty.png')"),
    new_markdown_cell(
        "## 6. Does the model describe the data?\n\n"
        "There are no truths for real data, so the check is on the data themselves: the "
        "residual T_obs minus the median posterior model should look like noise, its "
        "chi^2/dof (with the fitted noise level) should be close to 1, and the data should "
        "sit inside the posterior-predictive band (model plus noise drawn from the "
        "posterior) about 68 and 95 % of the time. A structured residual or chi^2/dof far "
        "from 1 means the foreground form or the trough shape is wrong, or the noise is not "
        "white."),
    new_code_cell("import json\n\n"
                  "print(json.dumps(json.loads((OUT / 'fit' / 'residuals.json').read_text()), "
                  "indent=1))\n"
                  "Image(filename=OUT / 'fit' / 'predictive_dynesty.png')"),
    new_markdown_cell(
        "The recovered-signal figure shows the posterior band of the trough model and of "
        "T_obs - T_fg (data minus the posterior foreground, which carries the noise). There "
        "is no dashed 'input signal' line: a measured spectrum has no truth."),
    new_code_cell("Image(filename=OUT / 'fit' / 'recovery.png')"),
    new_markdown_cell(
        "## 7. Model comparison on the data\n\n"
        "`compare_from_config` runs dynesty for every model of the `[compare]` grid on this "
        "spectrum and reports ln Z, ln B against the configured model with its error (the "
        "scatter over seeds), BIC/AIC and the residual rms of the best fit:\n\n"
        "- **signal against none**: ln B far above 5 is decisive on Jeffreys' scale;\n"
        "- **trough shape**: the flattened Gaussian against a plain Gaussian;\n"
        "- **foreground form**: the configured form against the others. Careful: with "
        "`auto_foreground` priors the families' prior volumes differ, so their ln B partly "
        "measures prior widths; BIC and the residual rms do not depend on them;\n"
        "- **bands**: signal against none in each band separately. Evidences of different "
        "bands are evidences of different data and are never compared with each other."),
    new_code_cell(
        "from eorinfer.pipeline.compare import compare_from_config\n\n"
        "comp = compare_from_config(cfg, OUT / 'compare', data=data, progress=False)\n"
        "print(open(comp['files']['md']).read())\n"
        "for r in comp['rows']:\n"
        "    print(f\"{r['model']:45s} residual rms {r['residual_rms_mk']:6.1f} mK\")\n"
        "print()\n"
        "print(open(OUT / 'compare' / 'compare_bands.md').read())"),
    new_markdown_cell(
        "## 8. Running this on a published release\n\n"
        "1. Download the release's spectrum table yourself (eorinfer never downloads it); "
        "for EDGES low-band (Bowman et al. 2018) it is the figure-1 data file, with columns "
        "for frequency, weight, sky temperature, residuals and model.\n"
        "2. Point the analysis at it: `python -m eorinfer fit models/measured_example.toml "
        "--set data.file=FILE`, or copy the TOML and set `[data] file`. If the reader does not "
        "recognise the column names it says which names it saw; map them with "
        "`[data.columns] freq = \"...\", t = \"...\", weight = \"...\"`. Every reading error "
        "names the file, the line and the column.\n"
        "3. Restrict `data.band_mhz` to the band the release analysed and add "
        "`data.flag_mhz` ranges for anything else to drop.\n"
        "4. Keep `noise.model = \"fit\"` when the table has no sigma (add "
        "`noise.fit_index = true` for a power-law noise level), or use the table's sigma "
        "column with `noise.model = \"given\"`.\n"
        "5. Choose the release's foreground form (`edges_poly` or `edges_physical`, "
        "nu_0 = 75 MHz) and priors wide enough to contain any trough you want to test, then "
        "`fit`, `compare` and `run` (for the report) as here.\n\n"
        "See `docs/measured.md` for every option."),
]

#: Notebooks committed with their outputs (executed in full, version-stamped).
STORED = ("01_array_design.ipynb", "02_inference.ipynb", "03_model_comparison.ipynb",
          "04_measured_data.ipynb")


def execute_stored(name: str) -> Path:
    """Execute a stored-output notebook in place with the full settings and stamp it."""
    import os

    import nbclient

    import eorinfer

    path = HERE / name
    nb = nbformat.read(path, as_version=4)
    env_small = os.environ.pop("EORINFER_NB_SMALL", None)
    try:
        nbclient.NotebookClient(nb, timeout=3600, kernel_name="python3",
                                resources={"metadata": {"path": str(HERE.parent)}}).execute()
    finally:
        if env_small is not None:
            os.environ["EORINFER_NB_SMALL"] = env_small
    nb.metadata["eorinfer_version"] = eorinfer.__version__
    nbformat.write(nb, path)
    return path


def write(name: str, cells: list) -> Path:
    """Write one notebook with empty outputs."""
    nb = new_notebook(cells=cells, metadata={
        "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"},
        "language_info": {"name": "python"}})
    path = HERE / name
    nbformat.write(nb, path)
    return path


def main() -> None:
    """Write the notebooks; ``--execute NN`` then runs stored-output notebook NN in full."""
    import sys

    for name, cells in (("01_array_design.ipynb", DESIGN), ("02_inference.ipynb", INFERENCE),
                        ("03_model_comparison.ipynb", COMPARE),
                        ("04_measured_data.ipynb", MEASURED)):
        execute = "--execute" in sys.argv
        if name in STORED and not execute and (HERE / name).is_file():
            continue  # keep its stored outputs; rewrite it with --execute
        if execute and name not in STORED:
            continue  # --execute touches the stored-output notebooks only
        print(write(name, cells))
    if "--execute" in sys.argv:
        want = sys.argv[sys.argv.index("--execute") + 1:]
        for name in STORED:
            if not want or name[:2] in want:
                print(execute_stored(name))


if __name__ == "__main__":
    main()
