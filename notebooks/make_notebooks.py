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
        "from eorinfer.pipeline.assemble_design import element_beam, run_design\n\n"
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
        "from eorinfer.pipeline.assemble_simulate import simulate\n"
        "from eorinfer.pipeline.run import element_config, station_config\n"
        "from eorinfer.products.design import write_design\n"
        "from eorinfer.report.pipeline_plots import chromaticity_residuals, plot_chromaticity\n\n"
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
        "from eorinfer.pipeline.observed_data import mock_data\n"
        "from eorinfer.pipeline.problem import build_problem\n\n"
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
    new_code_cell("import json\n\n"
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
        "from eorinfer.pipeline.measured_data import load_measured\n\n"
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
        "from eorinfer.pipeline.problem import build_problem\n\n"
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

PLUGINS = [
    new_markdown_cell(
        "# Plug-ins from your own modules: an emulator and a foreground family\n\n"
        "eorinfer runs the models its configuration names, and the names are open "
        "(`docs/extending.md`). This notebook takes two plug-ins that live **outside the "
        "package**, in `examples/plugins/`, through the Python API and through the command "
        "line:\n\n"
        "1. `physical_emulator.py`: a 21 cm signal model that **emulates** eorinfer's "
        "physical (ARES-like) model. It is a labelled **stand-in for a neural-network "
        "emulator such as globalemu**: a principal-component basis of the spectra whose "
        "coefficients are polynomials of the four parameters, trained offline by "
        "`train_physical_emulator.py` on 30 000 spectra of `signal.model = \"physical\"`. "
        "It is registered under a name, fitted with `eorinfer.Problem` and `eorinfer.sample`, "
        "fitted again by `eorinfer fit` from `examples/physical_emulator_fit.toml`, and "
        "compared by evidence with no signal and with the physical model it emulates "
        "(`eorinfer compare`).\n"
        "2. `my_foreground.py`: a foreground family (a power law times Legendre polynomials "
        "in ln nu), fitted by `eorinfer fit` from `examples/foreground_fit.toml`."),
    new_code_cell(PARAMS),
    new_markdown_cell(
        "## 1. Registering the emulator from its module\n\n"
        "The plug-ins' folder goes on `sys.path` (on the command line: `PYTHONPATH`). A "
        "configuration can then name the class as `\"physical_emulator:PhysicalEmulator\"`; "
        "here it is also registered under a short name, as a notebook or script would. The "
        "training script stored what it measured beside the weights: the number of training "
        "and held-out spectra, the held-out error on its 0.5 MHz grid and the training time "
        "(spectra and fit)."),
    new_code_cell(
        "import sys\n"
        "import time\n\n"
        "import numpy as np\n\n"
        "from eorinfer.signal import get_signal_model\n"
        "from eorinfer.utils.registry import signals\n\n"
        "EXAMPLES = Path(eorinfer.__file__).parents[1] / 'examples'\n"
        "sys.path.insert(0, str(EXAMPLES / 'plugins'))  # what PYTHONPATH=examples/plugins does\n"
        "import physical_emulator  # noqa: E402\n\n"
        "signals.register('physical_emulator', physical_emulator.PhysicalEmulator)\n"
        "emu = get_signal_model('physical_emulator')\n"
        "for p in emu.params:\n"
        "    print(f'{p.name:6s} [{p.lower:g}, {p.upper:g}] {p.unit:15s} {p.doc}')\n"
        "print(physical_emulator.training_summary())"),
    new_markdown_cell(
        "## 2. How close is it to the physical model?\n\n"
        "Fresh draws (log-uniform over the training box, a seed the training never used), "
        "each evaluated by the physical model itself and by the emulator, on channels at "
        "the emulator's grid nodes and half-way between them (where it interpolates "
        "linearly). The error is to be read against the noise of the example analysis: "
        "10 days, 2 MHz channels, sigma = 4.7 mK at 50 MHz, 1.5 mK at 80 MHz, 0.7 mK at "
        "110 MHz. The timings are for one parameter vector at a time (what a sampler that "
        "does not batch asks) and for a batch of 500."),
    new_code_cell(
        "from eorinfer.signal.physical import PhysicalModel\n\n"
        "physical = PhysicalModel(parameterisation='xi')\n"
        "box = np.array([physical_emulator.BOX[n] for n in physical_emulator.FREE])\n"
        "rng = np.random.default_rng(7)\n"
        "theta = 10 ** rng.uniform(np.log10(box[:, 0]), np.log10(box[:, 1]), (500, 4))\n"
        "nu = np.arange(50.0, 110.0 + 0.1, 0.25)\n"
        "on_node = np.isclose(nu % 0.5, 0.0)\n"
        "t0 = time.perf_counter()\n"
        "exact = physical(nu, theta)\n"
        "t_batch_phys = time.perf_counter() - t0\n"
        "t0 = time.perf_counter()\n"
        "approx = emu(nu, theta)\n"
        "t_batch_emu = time.perf_counter() - t0\n"
        "err = approx - exact\n"
        "print(f'spectra between {exact.min():.0f} and {exact.max():.0f} mK')\n"
        "for label, sel in (('grid nodes', on_node), ('between nodes', ~on_node)):\n"
        "    e = err[:, sel]\n"
        "    print(f'{label:14s}: rms {np.sqrt(np.mean(e**2)):.3f} mK, '\n"
        "          f'worst {np.abs(e).max():.2f} mK')\n"
        "t0 = time.perf_counter()\n"
        "for th in theta[:100]:\n"
        "    physical(nu, th)\n"
        "t_one_phys = (time.perf_counter() - t0) / 100\n"
        "t0 = time.perf_counter()\n"
        "for th in theta[:100]:\n"
        "    emu(nu, th)\n"
        "t_one_emu = (time.perf_counter() - t0) / 100\n"
        "print(f'one vector: physical {t_one_phys * 1e3:.2f} ms, emulator '\n"
        "      f'{t_one_emu * 1e3:.3f} ms; batch of 500: physical {t_batch_phys:.2f} s, '\n"
        "      f'emulator {t_batch_emu:.3f} s')"),
    new_code_cell(
        "import matplotlib\n\n"
        "matplotlib.use('Agg')\n"
        "import matplotlib.pyplot as plt  # noqa: E402\n"
        "from IPython.display import Image  # noqa: E402\n\n"
        "fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True,\n"
        "                                  gridspec_kw={'height_ratios': [2, 1]})\n"
        "for k in range(6):\n"
        "    line, = top.plot(nu, exact[k], lw=2, alpha=0.5)\n"
        "    top.plot(nu, approx[k], '--', color=line.get_color(), lw=1)\n"
        "    bottom.plot(nu, err[k], color=line.get_color(), lw=1)\n"
        "band = np.percentile(err, [2.5, 97.5], axis=0)\n"
        "bottom.fill_between(nu, *band, color='0.8', label='95 % of 500 draws')\n"
        "top.set_ylabel('delta T_b [mK]')\n"
        "top.set_title('physical model (thick) and its emulator (dashed)')\n"
        "bottom.set_ylabel('emulator - physical [mK]')\n"
        "bottom.set_xlabel('frequency [MHz]')\n"
        "bottom.legend(loc='lower right')\n"
        "fig.tight_layout()\n"
        "fig.savefig(OUT / 'emulator_error.png', dpi=90)\n"
        "Image(filename=OUT / 'emulator_error.png')"),
    new_markdown_cell(
        "## 3. A fit through the Python API\n\n"
        "`examples/physical_emulator_fit.toml` describes the analysis: a Gaussian beam on a "
        "nside-16 sky, 50-110 MHz in 2 MHz channels, 10 days, a degree-5 `linlog` foreground "
        "whose coefficients are marginalised, and the physical model's default signal "
        "injected through the emulator (a trough of about -129 mK at 69 MHz). The override "
        "names the emulator by its registered name. `eorinfer.Problem.from_config` builds "
        "the mock data and the likelihood, `eorinfer.sample` runs dynesty. The priors are "
        "log-uniform over the training box (the TOML's `[priors]`)."),
    new_code_cell(
        "from eorinfer.config import load_config\n\n"
        "toml = EXAMPLES / 'physical_emulator_fit.toml'\n"
        "cfg = load_config(toml, ['signal.model=physical_emulator', 'sampler.progress=false'])\n"
        "problem = eorinfer.Problem.from_config(cfg)\n"
        "print('sampled:', problem.param_names)\n"
        "t0 = time.perf_counter()\n"
        "result = eorinfer.sample(problem, 'dynesty', seed=42, nlive=100 if SMALL else 200)\n"
        "print(f'dynesty: {time.perf_counter() - t0:.1f} s, ln Z = {result.logz:.2f} +- '\n"
        "      f'{result.logzerr:.2f}')\n"
        "for name, m, s in zip(result.param_names, result.mean(), result.std()):\n"
        "    true = cfg.signal.params[name]\n"
        "    print(f'{name:6s} {m:10.4g} +- {s:<9.3g} true {true:<8g} '\n"
        "          f'({(m - true) / s:+.1f} sd)')"),
    new_markdown_cell(
        "T_min and xi_X (the Ly-alpha coupling threshold and the X-ray heating) are pinned "
        "by the trough; xi_LW less so; xi_UV (the ionising photons) mostly acts below "
        "z = 12, above 110 MHz, so its posterior stays close to its prior."),
    new_markdown_cell(
        "## 4. The same analysis from the command line\n\n"
        "A separate process knows nothing of the registration above: it finds the module "
        "through `PYTHONPATH` and the TOML's `signal.model = "
        "\"physical_emulator:PhysicalEmulator\"`. This is exactly\n\n"
        "```\nPYTHONPATH=examples/plugins eorinfer fit examples/physical_emulator_fit.toml\n```"),
    new_code_cell(
        "import csv\n"
        "import os\n"
        "import subprocess\n\n"
        "env = {**os.environ, 'PYTHONPATH': os.pathsep.join(\n"
        "    [str(EXAMPLES / 'plugins'), os.environ.get('PYTHONPATH', '')])}\n"
        "fit_small = ['--set', 'sampler.dynesty.nlive=100'] if SMALL else []\n"
        "proc = subprocess.run([sys.executable, '-m', 'eorinfer', 'fit', str(toml), '--out',\n"
        "                       str(OUT / 'fit'), '--set', 'sampler.progress=false', *fit_small],\n"
        "                      env=env, cwd=OUT, capture_output=True, text=True, check=True)\n"
        "print(proc.stderr)\n"
        "for row in csv.DictReader(open(OUT / 'fit' / 'summary.csv')):\n"
        "    print(f\"{row['param']:6s} {float(row['mean']):10.4g} +- {float(row['sd']):<9.3g} \"\n"
        "          f\"true {row['truth']}\")\n"
        "Image(filename=OUT / 'fit' / 'corner_dynesty.png')"),
    new_markdown_cell(
        "## 5. Comparing it by evidence\n\n"
        "`eorinfer compare` runs dynesty for every model of the TOML's `[compare]` section "
        "on the same mock data: the emulator (the reference), no signal, and the physical "
        "model itself. The physical model is built there in its direct parameterisation "
        "(`signal.parameterisation` belongs to `signal.model = \"physical\"`); with "
        "f_star = f_esc = 0.1 fixed, its priors (`[compare.priors.physical]`) are the "
        "emulator's, mapped (xi_LW = 0.1 N_lw, xi_X = 0.1 f_X, xi_UV = 0.01 N_ion). "
        "ln B(physical vs emulator) near 0 says the emulator is as good as the model it "
        "emulates for these data; ln B(none vs emulator) far below -5 says the trough is "
        "detected.\n\n"
        "```\nPYTHONPATH=examples/plugins eorinfer compare examples/physical_emulator_fit.toml\n"
        "```"),
    new_code_cell(
        "import json\n\n"
        "cmp_small = (['--set', 'compare.seeds=[1]', '--set',\n"
        "              'compare.sampler.dynesty.nlive=50'] if SMALL else [])\n"
        "t0 = time.perf_counter()\n"
        "proc = subprocess.run([sys.executable, '-m', 'eorinfer', 'compare', str(toml), '--out',\n"
        "                       str(OUT / 'compare'), *cmp_small],\n"
        "                      env=env, cwd=OUT, capture_output=True, text=True, check=True)\n"
        "print(f'compare: {time.perf_counter() - t0:.0f} s')\n"
        "for row in json.loads((OUT / 'compare' / 'compare.json').read_text())['rows']:\n"
        "    print(f\"{row['model']:45s} ln B vs emulator = \"\n"
        "          f\"{row['ln_bayes_vs_reference']:+7.2f} +- {row['ln_bayes_err']:.2f} \"\n"
        "          f\"({row['verdict']}); residual rms {row['residual_rms_mk']:.2f} mK\")"),
    new_markdown_cell(
        "## 6. A foreground family from its own module\n\n"
        "`my_foreground.LegendrePowerLaw` is T_fg = (nu/nu_0)^beta sum_i a_i "
        "P_i(ln(nu/nu_0) / ln 2): linear in its coefficients, so the likelihood integrates "
        "them out exactly. It spans the same functions as the built-in `linlog` family of the "
        "same degree (the projection of one basis on the other leaves nothing) in a "
        "better-conditioned basis, which the condition numbers show."),
    new_code_cell(
        "import my_foreground\n\n"
        "from eorinfer.foreground.linlog import LinLogForeground\n\n"
        "freq = np.arange(50.0, 110.0 + 1.0, 2.0)\n"
        "legendre = my_foreground.LegendrePowerLaw(5, 75.0, -2.5).basis(freq)\n"
        "linlog = LinLogForeground(5, 75.0, -2.5).basis(freq)\n"
        "coef, *_ = np.linalg.lstsq(legendre, linlog, rcond=None)\n"
        "print(f'condition number: Legendre {np.linalg.cond(legendre):.3g}, '\n"
        "      f'linlog {np.linalg.cond(linlog):.3g}; linlog columns left after projection on '\n"
        "      f'the Legendre basis: {np.abs(legendre @ coef - linlog).max():.1e} K per unit')"),
    new_markdown_cell(
        "The fit: a Gaussian trough (the built-in `gaussian` model, A = -150 mK at "
        "75 MHz, sigma = 10 MHz) on the same kind of sky, with this foreground family named "
        "`\"my_foreground:LegendrePowerLaw\"` in the TOML:\n\n"
        "```\nPYTHONPATH=examples/plugins eorinfer fit examples/foreground_fit.toml\n```"),
    new_code_cell(
        "proc = subprocess.run([sys.executable, '-m', 'eorinfer', 'fit',\n"
        "                       str(EXAMPLES / 'foreground_fit.toml'), '--out', str(OUT / 'fg'),\n"
        "                       '--set', 'sampler.progress=false', *fit_small],\n"
        "                      env=env, cwd=OUT, capture_output=True, text=True, check=True)\n"
        "print(proc.stderr)\n"
        "for row in csv.DictReader(open(OUT / 'fg' / 'summary.csv')):\n"
        "    print(f\"{row['param']:6s} {float(row['mean']):10.4g} +- {float(row['sd']):<9.3g} \"\n"
        "          f\"true {row['truth']}\")\n"
        "Image(filename=OUT / 'fg' / 'recovery.png')"),
    new_markdown_cell(
        "## What this shows\n\n"
        "- The emulator reproduces the physical model to about 0.05 mK rms (about 1 mK in "
        "the worst channel of 500 fresh draws), far below the noise, at a fraction of its "
        "cost per spectrum (the timings above).\n"
        "- Registered in Python or named `module:Class` in a TOML, it runs through "
        "`eorinfer.sample` and `eorinfer fit` like a built-in model: the injected "
        "T_min = 1e4 K and xi_X = 0.1 come back within 1 sd (T_min about 11 300 +- 3 200 K, "
        "xi_X about 0.117 +- 0.064).\n"
        "- By evidence it is indistinguishable from the physical model it emulates (ln B "
        "about +0.1 +- 0.2) and the trough is detected decisively (ln B(none) about -97).\n"
        "- The foreground family from its own module fits like a built-in one. The wide "
        "posterior of the trough depth A (-211 +- 59 mK for -150 mK injected, 1 sd away) "
        "measures how much of a broad Gaussian trough a degree-5 smooth foreground can "
        "absorb.\n\n"
        "`examples/README.md` lists the commands and these numbers; "
        "`tests/pipeline/test_plugin_examples.py` checks them."),
]

#: Notebooks committed with their outputs (executed in full, version-stamped).
STORED = ("01_array_design.ipynb", "02_inference.ipynb", "03_model_comparison.ipynb",
          "04_measured_data.ipynb", "05_plugins.ipynb")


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
                        ("04_measured_data.ipynb", MEASURED),
                        ("05_plugins.ipynb", PLUGINS)):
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
