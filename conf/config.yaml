# ristool's root config. The top-level keys below are the ones researchers override on the command line
# (`ristool evaluate method=zf distance=10 pt=10`); the groups interpolate them. `system/*` sets the defaults
# of hop, pt, antennas, users and elements for the paper's two settings.
defaults:
  - _self_
  - system: fig2
  - scenario: chain
  - channel: rayleigh
  - method: zf
  - profile: quick

distance: 10.0        # BS to users (m)
seed: 0               # seeds every random draw (channels, random phases)
device: auto          # auto | cpu | cuda
precision: complex64  # complex64 | complex128
output_dir: null      # the run folder; null: results/<job>/<timestamp>
channels: null        # a channel file (.npz or .mat) to read instead of generating
resume: false         # train: continue the run in output_dir from its last checkpoint
logger: none          # train: none | tb (TensorBoard scalars in output_dir/tb; needs the tensorboard package)
csi_error: 0.0        # methods design on H + E, E ~ CN(0, csi_error x each link's mean power); rates use H
ris:
  phase_bits: null         # null: continuous phases; b: quantise every method's phases to 2^b levels
  local_search: false      # after quantising: element-wise search over the 2^b levels
  local_search_sweeps: 2
