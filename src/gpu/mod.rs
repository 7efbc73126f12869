//! The GPU engine (wgpu): packing-finder kernels and the pixel painter.
