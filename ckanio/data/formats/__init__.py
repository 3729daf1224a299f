"""One reader (and where the layout has one, a writer) per published dataset layout: RoNIN, RIDI,
IMUNet, TLIO, RNIN, EuRoC, foot-mounted walks and ckanio's canonical HDF5."""
