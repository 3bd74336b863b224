"""Write the three walkthrough notebooks (outputs empty) with nbformat.

Run ``python notebooks/make_notebooks.py`` after editing the cells below; the notebooks
only call eorinfer. Each reads ``EORINFER_NB_SMALL`` (default ``1``: small, fast settings,
as CI runs them; set it to ``0`` for the full-size analysis).
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

PARAMS = '''import os
import tempfile
from pathlib import Path

SMALL = os.environ.get("EORINFER_NB_SMALL", "1") == "1"
OUT = Path(os.environ.get("EORINFER_NB_OUT") or tempfile.mkdtemp(prefix="eorinfer_nb_"))
print("small settings:", SMALL, "| outputs in", OUT)'''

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
    new_markdown_cell("## Design the weights (fast deterministic optimiser)"),
    new_code_cell(
        "from eorinfer.design.run import element_beam, run_design\n\n"
        "product = run_design(cfg)\n"
        "print(product.n_antennas, 'antennas,', int(product.kept.sum()), 'kept after pruning')\n"
        "print('worst deviation outside the main lobe (dB):', product.max_dev_db.max())"),
    new_markdown_cell("## eta_max and the relative noise Delta_rel for 10 days"),
    new_code_cell(
        "from eorinfer.design.noise import delta_rel\n\n"
        "d_rel = delta_rel(product.eta_max, cfg.freqs.step_mhz * 1e6,\n"
        "                  cfg.observation.integration_days * 86400)\n"
        "for f, e, d in zip(product.freq_mhz, product.eta_max, d_rel):\n"
        "    print(f'{f:6.1f} MHz  eta_max = {e:.3f}  Delta_rel = {d:.2e}')"),
    new_markdown_cell("## Figures: weights, beam profiles, eta_max, pruned layout"),
    new_code_cell(
        "from eorinfer.report import design_plots\n\n"
        "design_plots.plot_weight_maps(product)"),
    new_code_cell("design_plots.plot_beam_profiles(product, element_beam(cfg), "
                  "theta_b_deg=cfg.design.theta_b_deg)"),
    new_code_cell("design_plots.plot_eta_max(product)"),
    new_code_cell("design_plots.plot_layout(product)"),
    new_markdown_cell("## Chromaticity: the element alone against the array, same sky"),
    new_code_cell(
        "import dataclasses\n\n"
        "from eorinfer.design.products import write_design\n"
        "from eorinfer.pipeline.run import element_config, station_config\n"
        "from eorinfer.report.pipeline_plots import chromaticity_residuals, plot_chromaticity\n"
        "from eorinfer.simulate import simulate\n\n"
        "design_path = write_design(product, OUT / 'design.nc')\n"
        "array = simulate(station_config(cfg, design_path))\n"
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
    new_markdown_cell("## Fit with emcee and dynesty"),
    new_code_cell(
        "from eorinfer.inference import fit\n\n"
        "results = fit(cfg, sampler='both', outdir=OUT / 'fit', data=data)\n"
        "{name: (r.samples.shape, r.logz) for name, r in results.items()}"),
    new_code_cell(
        "from eorinfer.results.diagnostics import summarise\n\n"
        "for row in summarise(list(results.values()), data.truth):\n"
        "    print(row)"),
    new_code_cell("print((OUT / 'fit' / 'comparison.csv').read_text())"),
    new_code_cell("from IPython.display import Image\n\n"
                  "Image(filename=OUT / 'fit' / 'recovery.png')"),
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
        "         'compare.nlive=40', 'compare.dlogz=1.0', 'sampler.dynesty.sample=unif']\n"
        "cfg = default_config(overrides + (small if SMALL else []))\n"
        "cfg.compare"),
    new_code_cell(
        "from eorinfer.pipeline.compare import compare_from_config\n\n"
        "out = compare_from_config(cfg, OUT / 'compare', progress=False)\n"
        "print(open(out['files']['md']).read())"),
    new_code_cell(
        "best = max(out['rows'], key=lambda r: r['logz_mean'])\n"
        "print('highest evidence:', best['model'])"),
]


def write(name: str, cells: list) -> Path:
    """Write one notebook with empty outputs."""
    nb = new_notebook(cells=cells, metadata={
        "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"},
        "language_info": {"name": "python"}})
    path = HERE / name
    nbformat.write(nb, path)
    return path


def main() -> None:
    """Write all three notebooks."""
    for name, cells in (("01_array_design.ipynb", DESIGN), ("02_inference.ipynb", INFERENCE),
                        ("03_model_comparison.ipynb", COMPARE)):
        print(write(name, cells))


if __name__ == "__main__":
    main()
