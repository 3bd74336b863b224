"""E- and H-plane profiles (report.simulate_plots) of analytic beams, and their figure."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.beam.analytic import DipoleBeam, GaussianBeam
from eorinfer.report.simulate_plots import beam_profiles, plot_beam_profiles, save_figure


def test_gaussian_profiles_in_db():
    beam = GaussianBeam(15.0, 75.0, width_index=1.0)
    theta, e_db, h_db = beam_profiles(beam, [75.0, 150.0], np.array([-15.0, 0.0, 7.5, 15.0]))
    np.testing.assert_allclose(e_db, h_db, atol=1e-12)  # circularly symmetric
    np.testing.assert_allclose(e_db[0], 10 * np.log10(np.exp([-0.5, 0.0, -0.125, -0.5])),
                               atol=1e-12)
    assert e_db[1, 2] == pytest.approx(10 * np.log10(np.exp(-0.5)), abs=1e-12)


def test_dipole_e_plane_has_the_end_fire_null_and_h_plane_does_not():
    beam = DipoleBeam(None, height_m=0.0)
    theta, e_db, h_db = beam_profiles(beam, [70.0], np.array([0.0, 60.0, 89.9]))
    assert e_db[0, 0] == pytest.approx(0.0, abs=1e-12)
    assert e_db[0, 2] < -60 and h_db[0, 2] < -20  # ground plane kills the horizon too
    assert e_db[0, 1] < h_db[0, 1]  # E-plane narrower than H-plane


def test_profile_figure_is_written(tmp_path):
    fig = plot_beam_profiles(GaussianBeam(15.0, 75.0, 1.0), [50.0, 80.0, 110.0])
    assert len(fig.axes) == 2
    assert [ax.get_title() for ax in fig.axes] == ["E-plane (east-west)",
                                                  "H-plane (north-south)"]
    assert len(fig.axes[0].lines) == 3
    path = save_figure(fig, tmp_path / "profiles.png")
    assert path.stat().st_size > 1000 and path.read_bytes()[:4] == b"\x89PNG"
