"""Protocol steps (precompression, permeation, growth, postgrowth) and the run driver."""
