"""From files to model input: ``ImuSequence`` (one walk, frames and units in sequence.py), the
dataset readers of each published layout (formats/), the synthetic pedestrian generator
(synthetic/), dataset specs (``KIND:PATH``), the 8:1:1 split and the windows a model sees.
Imports ckanio.utils only (and ckanio.storage.ownership where it writes a dataset)."""
