"""Helpers every room may use: errors (one line naming the file and the problem), geometry
(quaternions, rotations), progress lines, evenly spaced indices and the trapezoid integral, the
torch device, torch.compile's payoff rule, dict differences. Imports nothing else of ckanio."""
