"""Roughness power spectra (spec §4): self-affine and tabulated spectra, measured topographies, self-affine fits.

q in rad/m, C(q) in m⁴, h_rms² = 2π∫qC dq (Persson's convention) throughout.
"""

from .fit import SelfAffineFit, fit_self_affine
from .measured import ResolutionWarning, from_topography, profile_to_isotropic, stitch
from .spectrum import SelfAffine, Tabulated, load_psd_csv, tail_hurst

__all__ = ["ResolutionWarning", "SelfAffine", "SelfAffineFit", "Tabulated", "fit_self_affine", "from_topography",
           "load_psd_csv", "profile_to_isotropic", "stitch", "tail_hurst"]
