//! The device side of the GPU port: acquiring a Vulkan adapter through wgpu, buffers, textures,
//! compute dispatches and read-back. Nothing here knows brume's algorithms; the port's kernels
//! (`fog.rs`, `smoke.rs` and their `.wgsl`) are built on these helpers.
//!
//! Acquisition never panics on a machine without a driver: [`acquire`] returns
//! [`Acquired::Skipped`] with the reason, and the test binary prints one line saying the port
//! was skipped and how to enable it. With `BRUME_GPU_REQUIRED=1` (set by `.ci/run`) a missing
//! adapter is a failure instead.

use std::time::{Duration, Instant};
use wgpu::util::DeviceExt;

/// The environment variable under which a missing adapter fails the test instead of skipping it.
pub const REQUIRED_VAR: &str = "BRUME_GPU_REQUIRED";

/// A device and its queue, with what the adapter reports about itself.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// The optional features this port asked for and the adapter granted.
    #[allow(dead_code)] // for ports that branch on them; this one requests and reports them
    pub features: wgpu::Features,
}

/// The result of [`acquire`].
pub enum Acquired {
    Ready(Gpu),
    /// No adapter or no device: the reason, in words.
    Skipped(String),
}

/// Optional features the port uses where the adapter has them: f16 in shaders (for the
/// round-to-nearest 16-bit storage path), filtering of 32-bit float textures, and r16float /
/// rgba16float as storage textures (the store path the thesis' 16-bit volumes imply).
pub const WANTED: wgpu::Features = wgpu::Features::SHADER_F16
    .union(wgpu::Features::FLOAT32_FILTERABLE)
    .union(wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES);

/// Requests a Vulkan adapter (any kind: a discrete GPU or Mesa's lavapipe) and a device with
/// [`WANTED`]'s features that it supports and the adapter's own limits.
pub fn acquire() -> Acquired {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::VULKAN;
    let instance = wgpu::Instance::new(desc);
    let adapter = match pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        force_fallback_adapter: false,
        compatible_surface: None,
        apply_limit_buckets: false,
    })) {
        Ok(a) => a,
        Err(e) => return Acquired::Skipped(format!("no Vulkan adapter ({e})")),
    };
    let features = adapter.features() & WANTED;
    let device = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("brume gpu port"),
        required_features: features,
        required_limits: adapter.limits(),
        ..Default::default()
    }));
    match device {
        Ok((device, queue)) => Acquired::Ready(Gpu {
            device,
            queue,
            info: adapter.get_info(),
            features,
        }),
        Err(e) => Acquired::Skipped(format!(
            "the Vulkan adapter {} refused a device ({e})",
            adapter.get_info().name
        )),
    }
}

/// One binding of a dispatch, in binding-number order of group 0.
pub enum Bind<'a> {
    Buffer(&'a wgpu::Buffer),
    Texture(&'a wgpu::TextureView),
    Sampler(&'a wgpu::Sampler),
}

impl Gpu {
    /// A short description of the adapter for reports.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, driver {} {})",
            self.info.name, self.info.device_type, self.info.driver, self.info.driver_info
        )
    }

    /// A storage buffer holding `data` (also a copy source and destination).
    pub fn storage<T: bytemuck::Pod>(&self, label: &str, data: &[T]) -> wgpu::Buffer {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        // wgpu refuses zero-sized bindings: an empty array gets one padding word
        let padded;
        let contents = if bytes.is_empty() {
            padded = [0u8; 4];
            &padded[..]
        } else {
            bytes
        };
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// A zeroed storage buffer of `len` elements of `T`.
    pub fn storage_zeroed<T: bytemuck::Pod>(&self, label: &str, len: usize) -> wgpu::Buffer {
        self.storage::<T>(label, &vec![T::zeroed(); len])
    }

    /// A uniform buffer holding `value` (a `#[repr(C)]` struct laid out as WGSL's uniform rules
    /// require: the caller pads to 16 bytes).
    pub fn uniform<T: bytemuck::Pod>(&self, label: &str, value: &T) -> wgpu::Buffer {
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::bytes_of(value),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// Compiles `wgsl` and builds the compute pipeline of `entry` with an automatic layout.
    ///
    /// # Panics
    /// With the compiler's message if the shader does not compile or validate.
    pub fn pipeline(&self, label: &str, wgsl: &str, entry: &str) -> wgpu::ComputePipeline {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(wgsl.into()),
            });
        let p = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            });
        if let Some(e) = pollster::block_on(scope.pop()) {
            panic!("shader {label}, entry {entry}: {e}");
        }
        p
    }

    /// A bind group for group 0 of `pipeline`, bindings 0, 1, 2, … in order.
    pub fn bind(&self, pipeline: &wgpu::ComputePipeline, binds: &[Bind]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = binds
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: match b {
                    Bind::Buffer(buf) => buf.as_entire_binding(),
                    Bind::Texture(v) => wgpu::BindingResource::TextureView(v),
                    Bind::Sampler(s) => wgpu::BindingResource::Sampler(s),
                },
            })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        })
    }

    /// Records one dispatch of `pipeline` with `group` over `workgroups`, submits it and waits
    /// for it to finish; returns the wall time from submission to completion.
    pub fn dispatch(
        &self,
        pipeline: &wgpu::ComputePipeline,
        group: &wgpu::BindGroup,
        workgroups: [u32; 3],
    ) -> Duration {
        self.dispatches(&[(pipeline, group, workgroups)])
    }

    /// Records several dispatches in order in one compute pass (each sees the previous one's
    /// writes), submits them and waits; returns the wall time from submission to completion.
    pub fn dispatches(
        &self,
        list: &[(&wgpu::ComputePipeline, &wgpu::BindGroup, [u32; 3])],
    ) -> Duration {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: None,
                timestamp_writes: None,
            });
            for (p, g, w) in list {
                pass.set_pipeline(p);
                pass.set_bind_group(0, Some(*g), &[]);
                pass.dispatch_workgroups(w[0], w[1], w[2]);
            }
        }
        let t = Instant::now();
        self.queue.submit([enc.finish()]);
        self.wait();
        let dt = t.elapsed();
        if let Some(e) = pollster::block_on(scope.pop()) {
            panic!("dispatch: {e}");
        }
        dt
    }

    /// Blocks until the queue is idle.
    pub fn wait(&self) {
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: None,
            })
            .expect("device poll");
    }

    /// Copies `buffer` back to the host as `T`s.
    pub fn read<T: bytemuck::Pod>(&self, buffer: &wgpu::Buffer) -> Vec<T> {
        let size = buffer.size();
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("read-back"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        enc.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
        self.queue.submit([enc.finish()]);
        staging.map_async(wgpu::MapMode::Read, .., |r| {
            r.expect("map read-back buffer")
        });
        self.wait();
        let v = bytemuck::cast_slice::<u8, T>(&staging.get_mapped_range(..).expect("mapped range"))
            .to_vec();
        staging.unmap();
        v
    }

    /// A 2D or 3D texture of `format` (`size.depth_or_array_layers > 1` with `D3` for 3D),
    /// filled with `bytes` (tightly packed rows of `bytes_per_texel × width`), usable for
    /// sampling, storage (where the format allows) and copies.
    pub fn texture(
        &self,
        label: &str,
        dimension: wgpu::TextureDimension,
        size: wgpu::Extent3d,
        format: wgpu::TextureFormat,
        bytes_per_texel: u32,
        storage: bool,
        bytes: Option<&[u8]>,
    ) -> wgpu::Texture {
        let mut usage = wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_DST
            | wgpu::TextureUsages::COPY_SRC;
        if storage {
            usage |= wgpu::TextureUsages::STORAGE_BINDING;
        }
        let t = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension,
            format,
            usage,
            view_formats: &[],
            texture_binding_view_dimension: None,
        });
        if let Some(b) = bytes {
            self.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &t,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                b,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(bytes_per_texel * size.width),
                    rows_per_image: Some(size.height),
                },
                size,
            );
        }
        t
    }

    /// Copies a texture back to the host (tightly packed, `bytes_per_texel` per texel).
    pub fn read_texture(&self, t: &wgpu::Texture, bytes_per_texel: u32) -> Vec<u8> {
        let size = t.size();
        let row = bytes_per_texel * size.width;
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let layers = size.depth_or_array_layers;
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("texture read-back"),
            size: (padded * size.height * layers) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: t,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &staging,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(size.height),
                },
            },
            size,
        );
        self.queue.submit([enc.finish()]);
        staging.map_async(wgpu::MapMode::Read, .., |r| {
            r.expect("map texture read-back")
        });
        self.wait();
        let mapped = staging.get_mapped_range(..).expect("mapped range");
        let mut out = Vec::with_capacity((row * size.height * layers) as usize);
        for r in 0..(size.height * layers) as usize {
            let s = r * padded as usize;
            out.extend_from_slice(&mapped[s..s + row as usize]);
        }
        drop(mapped);
        staging.unmap();
        out
    }
}

/// Workgroups of `size` invocations covering `n` items (at least one workgroup).
pub fn groups(n: usize, size: u32) -> u32 {
    (n as u32).div_ceil(size).max(1)
}
