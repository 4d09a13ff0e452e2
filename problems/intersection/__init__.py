"""The unsignalized T-junction of Bouton, Cosgun and Kochenderfer (IEEE IV 2017)."""
