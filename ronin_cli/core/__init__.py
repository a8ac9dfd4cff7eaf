"""Pure functions on arrays: resampling, frames, orientation, integration, metrics, baselines."""
