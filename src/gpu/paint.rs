//! The GPU painter (`shaders/paint.wgsl`): a [`PixelField`] and a
//! [`Palette`] to an RGBA8 texture, byte for byte what
//! [`crate::paint::paint_pixels`] computes; and the one texture readback
//! helper, used by PNG export and tests.

use super::device::GpuContext;
use super::layout::PaintParams;
use super::shader::{PAINT_WORKGROUP, paint_source};
use crate::error::BasinsError;
use crate::paint::{LABEL_SCALAR, Palette, PixelField, RAMP_LEN};

fn gpu_err(msg: impl Into<String>) -> BasinsError {
    BasinsError::Gpu(msg.into())
}

/// Texture format of painted maps.
pub const PAINT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The painter pipeline (label `basins::paint`), made once per device.
pub struct Painter {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

/// A painted map on the device: sampled by a UI, copied out by [`read_texture_rgba8`].
pub struct PaintedTexture {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    pub width: u32,
    pub height: u32,
}

fn entry(binding: u32, ty: wgpu::BindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty,
        count: None,
    }
}

fn storage_ro() -> wgpu::BindingType {
    wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Storage { read_only: true },
        has_dynamic_offset: false,
        min_binding_size: None,
    }
}

/// The palette as RGBA8 packed into u32, red in the low byte (`unpack4x8unorm`).
fn pack_palette(palette: &Palette) -> Vec<u32> {
    palette
        .colors
        .iter()
        .map(|c| u32::from_le_bytes(*c))
        .collect()
}

/// Refuse what `paint_pixel` would panic on: labels past the palette, a ramp
/// that does not fit, mismatched lengths.
pub fn check_field(field: &PixelField, palette: &Palette) -> Result<(), BasinsError> {
    let pixels = field.width as usize * field.height as usize;
    if field.labels.len() != pixels || field.values.len() != pixels {
        return Err(BasinsError::invalid(format!(
            "pixel field of {}x{} has {} labels and {} values",
            field.width,
            field.height,
            field.labels.len(),
            field.values.len()
        )));
    }
    let n = palette.colors.len();
    if let Some(bad) = field
        .labels
        .iter()
        .find(|&&l| l != LABEL_SCALAR && l as usize >= n)
    {
        return Err(BasinsError::invalid(format!(
            "label {bad} is past the palette of {n} colours"
        )));
    }
    let uses_ramp = field.labels.contains(&LABEL_SCALAR);
    if uses_ramp && palette.ramp_offset as usize + RAMP_LEN > n {
        return Err(BasinsError::invalid(format!(
            "palette of {n} colours has no {RAMP_LEN}-entry ramp at offset {}",
            palette.ramp_offset
        )));
    }
    Ok(())
}

impl Painter {
    pub fn new(ctx: &GpuContext) -> Result<Painter, BasinsError> {
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("basins::paint"),
            source: wgpu::ShaderSource::Wgsl(paint_source().into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("basins::paint"),
            entries: &[
                entry(
                    0,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
                entry(1, storage_ro()),
                entry(2, storage_ro()),
                entry(3, storage_ro()),
                entry(
                    4,
                    wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::WriteOnly,
                        format: PAINT_FORMAT,
                        view_dimension: wgpu::TextureViewDimension::D2,
                    },
                ),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("basins::paint"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("basins::paint::paint"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("paint"),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(gpu_err(format!(
                "paint pipeline: {}",
                super::device::with_sources(&e)
            )));
        }
        ctx.check()?;
        Ok(Painter { layout, pipeline })
    }

    /// Paint `field` into a new texture (`Rgba8Unorm`, storage + copy source
    /// + sampled) and wait for it.
    pub fn paint(
        &self,
        ctx: &GpuContext,
        field: &PixelField,
        palette: &Palette,
    ) -> Result<PaintedTexture, BasinsError> {
        check_field(field, palette)?;
        let (width, height) = (field.width, field.height);
        if width == 0 || height == 0 {
            return Err(BasinsError::invalid("cannot paint an empty pixel field"));
        }
        let max = ctx.device.limits().max_texture_dimension_2d;
        if width > max || height > max {
            return Err(gpu_err(format!(
                "{width}x{height} exceeds the device's texture limit {max}"
            )));
        }
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("basins::paint::image"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: PAINT_FORMAT,
            usage: wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let params = PaintParams {
            width,
            height,
            ramp_offset: palette.ramp_offset,
            n_colors: palette.colors.len() as u32,
            range_lo: field.range[0],
            range_hi: field.range[1],
            _pad0: 0,
            _pad1: 0,
        };
        let buffer = |label: &str, bytes: &[u8], usage: wgpu::BufferUsages| {
            let b = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: (bytes.len() as u64).max(16),
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            ctx.queue.write_buffer(&b, 0, bytes);
            b
        };
        let colors = pack_palette(palette);
        let params_buf = buffer(
            "basins::paint::params",
            bytemuck::bytes_of(&params),
            wgpu::BufferUsages::UNIFORM,
        );
        let labels_buf = buffer(
            "basins::paint::labels",
            bytemuck::cast_slice(&field.labels),
            wgpu::BufferUsages::STORAGE,
        );
        let values_buf = buffer(
            "basins::paint::values",
            bytemuck::cast_slice(&field.values),
            wgpu::BufferUsages::STORAGE,
        );
        let colors_buf = buffer(
            "basins::paint::colors",
            bytemuck::cast_slice(&colors),
            wgpu::BufferUsages::STORAGE,
        );
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("basins::paint"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: params_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: labels_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: values_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: colors_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
            ],
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("basins::paint"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("basins::paint::paint"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(
                width.div_ceil(PAINT_WORKGROUP),
                height.div_ceil(PAINT_WORKGROUP),
                1,
            );
        }
        ctx.queue.submit([encoder.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(gpu_err(format!(
                "painting: {}",
                super::device::with_sources(&e)
            )));
        }
        ctx.wait()?;
        Ok(PaintedTexture {
            texture,
            view,
            width,
            height,
        })
    }
}

/// Copy an RGBA8 texture back: rows padded to 256 bytes on the device
/// (`COPY_BYTES_PER_ROW_ALIGNMENT`), unpadded here; `4 * width * height`
/// bytes, row 0 at the top. The one readback helper of PNG export and tests.
pub fn read_texture_rgba8(
    ctx: &GpuContext,
    texture: &wgpu::Texture,
) -> Result<Vec<u8>, BasinsError> {
    let size = texture.size();
    let (width, height) = (size.width, size.height);
    let bytes_per_pixel = texture
        .format()
        .block_copy_size(None)
        .ok_or_else(|| gpu_err("texture format has no fixed block size"))?;
    if bytes_per_pixel != 4 {
        return Err(gpu_err(format!(
            "expected an RGBA8 texture, got {:?}",
            texture.format()
        )));
    }
    let row = 4 * width;
    let padded =
        row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let total = u64::from(padded) * u64::from(height);
    let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("basins::paint::readback"),
        size: total,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("basins::paint::readback"),
        });
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &staging,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    ctx.queue.submit([encoder.finish()]);
    let bytes = ctx.map_read(&staging, total)?;
    let mut out = Vec::with_capacity((row * height) as usize);
    for r in 0..height as usize {
        let start = r * padded as usize;
        out.extend_from_slice(&bytes[start..start + row as usize]);
    }
    Ok(out)
}

/// Paint `field` with `palette` on the device and read the RGBA8 rows back.
pub fn paint_on_gpu(
    ctx: &GpuContext,
    field: &PixelField,
    palette: &Palette,
) -> Result<Vec<u8>, BasinsError> {
    let painter = Painter::new(ctx)?;
    let painted = painter.paint(ctx, field, palette)?;
    read_texture_rgba8(ctx, &painted.texture)
}

impl crate::paint::PixelPainter for GpuContext {
    fn paint(&self, field: &PixelField, palette: &Palette) -> Result<Vec<u8>, BasinsError> {
        paint_on_gpu(self, field, palette)
    }
}
