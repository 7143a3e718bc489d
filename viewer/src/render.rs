//! Drawing the folded mesh with wgpu: the same pipeline renders offscreen (`origami render`,
//! `.png` outputs), into the window and into the web page, taking node positions from a vertex
//! buffer of 16-byte records, so the window can draw from the GPU solver's own buffer without
//! reading it back (vertex buffers rather than storage: WebGL2 has no storage buffers in the
//! vertex stage).

use clap::ValueEnum;
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

/// Camera placement for renders (CAD convention, z up; the paper's front is its +z side).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum View {
    /// From −y, looking along +y.
    Front,
    /// From +y, looking along −y.
    Back,
    /// From (1, −1, 1), looking at the centre.
    Iso,
    /// From +z, looking down at the paper's front.
    Top,
}

/// Why a render could not be made or encoded.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No GPU adapter (or device) to draw with.
    #[error("no GPU to render with: {0}")]
    Gpu(#[from] gpu_solver::GpuError),
    /// Reading the image back from the GPU failed.
    #[error("reading the image back from the GPU failed: {0}")]
    Readback(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Png(#[from] png::EncodingError),
}

/// MSAA samples for every render.
pub const SAMPLES: u32 = 4;
/// Depth format.
pub const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Background colour (linear RGB as written: the PNG stores these bytes).
pub const BACKGROUND: [f64; 3] = [0.96, 0.96, 0.96];

/// The camera uniform (`Camera` in render.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CameraUniform {
    pub view_proj: [[f32; 4]; 4],
    pub light: [f32; 4],
    pub mode: [f32; 4],
}

/// An orbiting camera, z up: it looks at `center` from `distance` along `dir`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The point looked at.
    pub center: Vec3,
    /// Unit vector from the centre to the eye.
    pub dir: Vec3,
    /// Distance to the eye.
    pub distance: f32,
    /// Vertical field of view, radians.
    pub fovy: f32,
}

impl Camera {
    /// A camera for one of the named views, fitted to points (CAD convention, z up: front
    /// looks along +y, back along −y, top down −z, iso from (1, −1, 1)).
    pub fn for_view(view: View, points: &[[f32; 3]]) -> Camera {
        let dir = match view {
            View::Front => Vec3::new(0.0, -1.0, 0.0),
            View::Back => Vec3::new(0.0, 1.0, 0.0),
            View::Top => Vec3::new(0.0, 0.0, 1.0),
            View::Iso => Vec3::new(1.0, -1.0, 1.0).normalize(),
        };
        let mut c = Camera {
            center: Vec3::ZERO,
            dir,
            distance: 3.0,
            fovy: 35f32.to_radians(),
        };
        c.fit(points, 1.0);
        c
    }

    /// Centres on the points' bounding box and backs off until their bounding sphere fits.
    pub fn fit(&mut self, points: &[[f32; 3]], aspect: f32) {
        if points.is_empty() {
            return;
        }
        let (lo, hi) = points.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(Vec3::from(*p)), hi.max(Vec3::from(*p))),
        );
        self.center = (lo + hi) / 2.0;
        let r = points
            .iter()
            .map(|p| (Vec3::from(*p) - self.center).length())
            .fold(1e-6, f32::max);
        let half = (self.fovy / 2.0).min((self.fovy / 2.0).tan().atan2(1.0 / aspect.min(1.0)));
        self.distance = 1.15 * r / half.sin();
    }

    /// The up vector: z, or y when looking straight down or up.
    pub fn up(&self) -> Vec3 {
        if self.dir.z.abs() > 0.999 {
            Vec3::Y
        } else {
            Vec3::Z
        }
    }

    /// View-projection matrix for an aspect ratio (width / height).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let eye = self.center + self.dir * self.distance;
        let view = Mat4::look_at_rh(eye, self.center, self.up());
        let near = (self.distance * 0.01).max(1e-4);
        let proj = Mat4::perspective_rh(self.fovy, aspect, near, self.distance * 10.0);
        proj * view
    }

    /// Turns the camera about the centre (yaw about z, pitch towards or away from z).
    pub fn orbit(&mut self, dyaw: f32, dpitch: f32) {
        let pitch = self.dir.z.clamp(-1.0, 1.0).asin();
        let yaw = self.dir.y.atan2(self.dir.x);
        let pitch = (pitch + dpitch).clamp(-1.55, 1.55);
        let yaw = yaw + dyaw;
        self.dir = Vec3::new(
            pitch.cos() * yaw.cos(),
            pitch.cos() * yaw.sin(),
            pitch.sin(),
        );
    }

    /// World units per pixel at the centre's depth, in a view `height_px` pixels tall.
    pub fn world_per_pixel(&self, height_px: f32) -> f32 {
        2.0 * self.distance * (self.fovy / 2.0).tan() / height_px.max(1.0)
    }

    /// The screen's right and up directions in the world.
    fn screen_axes(&self) -> (Vec3, Vec3) {
        let right = self.up().cross(self.dir).normalize_or_zero();
        (right, self.dir.cross(right).normalize_or_zero())
    }

    /// Moves the view with a pointer moved by `d` pixels (y down) in a view `height_px` tall:
    /// the point under the pointer stays under it.
    pub fn pan(&mut self, d: glam::Vec2, height_px: f32) {
        let (right, up) = self.screen_axes();
        self.center += (-right * d.x + up * d.y) * self.world_per_pixel(height_px);
    }

    /// Where `p` appears in the view `rect` (x, y, width, height, in pixels, y down); `None`
    /// behind the eye.
    pub fn screen_of(&self, p: Vec3, rect: [f32; 4]) -> Option<glam::Vec2> {
        let [x, y, w, h] = rect;
        let clip = self.view_proj(w / h.max(1.0)) * p.extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.truncate() / clip.w;
        Some(glam::Vec2::new(
            x + (ndc.x + 1.0) / 2.0 * w,
            y + (1.0 - ndc.y) / 2.0 * h,
        ))
    }

    /// The point nearest to the pixel `at` in `rect`, if one appears within `radius` pixels.
    pub fn pick(
        &self,
        points: &[[f32; 3]],
        at: glam::Vec2,
        rect: [f32; 4],
        radius: f32,
    ) -> Option<usize> {
        points
            .iter()
            .enumerate()
            .filter_map(|(i, p)| {
                self.screen_of(Vec3::from(*p), rect)
                    .map(|s| (i, (s - at).length()))
            })
            .filter(|(_, d)| *d < radius)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// Where `p` goes when dragged to the pixel `at` of `rect`: moved in the plane through it
    /// that faces the camera.
    pub fn drag_target(&self, p: Vec3, at: glam::Vec2, rect: [f32; 4]) -> Option<Vec3> {
        let d = at - self.screen_of(p, rect)?;
        let (right, up) = self.screen_axes();
        Some(p + (right * d.x - up * d.y) * self.world_per_pixel(rect[3]))
    }

    /// The uniform block.
    pub fn uniform(&self, aspect: f32, strain_mode: bool) -> CameraUniform {
        let light = (self.dir + self.up() * 0.5).normalize();
        CameraUniform {
            view_proj: self.view_proj(aspect).to_cols_array_2d(),
            light: [light.x, light.y, light.z, 0.0],
            mode: [if strain_mode { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0],
        }
    }
}

/// Strain colours (METHOD.md §5): hue from 0.7 (blue, no strain) down to 0 (red) at `clip`,
/// linearly, full saturation and value. `None` unless `strain_mode`.
pub fn vertex_colors(strain_mode: bool, strain: &[f32], clip: f32) -> Option<Vec<[f32; 3]>> {
    strain_mode.then(|| {
        strain
            .iter()
            .map(|&s| {
                let t = if clip > 0.0 {
                    (s / clip).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                hsv(0.7 * (1.0 - t), 1.0, 1.0)
            })
            .collect()
    })
}

fn hsv(h: f32, s: f32, v: f32) -> [f32; 3] {
    let h6 = (h.rem_euclid(1.0)) * 6.0;
    let i = h6.floor();
    let f = h6 - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
    match i as i32 {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    }
}

/// The render pipeline for one colour format.
pub struct Renderer {
    pipeline: wgpu::RenderPipeline,
    /// The edge lines, one pipeline per kind (lines.wgsl's `KIND`).
    lines: [wgpu::RenderPipeline; 4],
    layout: wgpu::BindGroupLayout,
}

/// A node record in the position and colour buffers: `[f32; 4]` (xyz and one unused float).
const NODE_STRIDE: u64 = 16;

impl Renderer {
    /// Builds the faces' pipeline (render.wgsl) and the edge lines' (lines.wgsl) for `format`
    /// with [`SAMPLES`]× MSAA and depth.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Renderer {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let faces = device.create_shader_module(wgpu::include_wgsl!("render.wgsl"));
        let faces = pipeline(
            device,
            &faces,
            &layout,
            format,
            wgpu::PrimitiveTopology::TriangleList,
            None,
        );
        let lines = device.create_shader_module(wgpu::include_wgsl!("lines.wgsl"));
        let lines = std::array::from_fn(|kind| {
            pipeline(
                device,
                &lines,
                &layout,
                format,
                wgpu::PrimitiveTopology::LineList,
                Some(kind as u32),
            )
        });
        Renderer {
            pipeline: faces,
            lines,
            layout,
        }
    }

    /// The bind group layout: the camera uniform.
    pub fn layout(&self) -> &wgpu::BindGroupLayout {
        &self.layout
    }

    /// A bind group over a camera uniform ([`CameraUniform`]).
    pub fn bind(&self, device: &wgpu::Device, camera: &wgpu::Buffer) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("render"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: camera.as_entire_binding(),
            }],
        })
    }

    /// Records the faces' draw: node positions (`[f32; 4]` records, a buffer with `VERTEX`
    /// usage) and the mesh's colours and triangles.
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        bind: &wgpu::BindGroup,
        positions: &wgpu::Buffer,
        mesh: &MeshBuffers,
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind, &[]);
        pass.set_vertex_buffer(0, positions.slice(..));
        pass.set_vertex_buffer(1, mesh.colors.slice(..));
        pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..mesh.count, 0, 0..1);
    }

    /// Records the faces and then the edge lines of the kinds shown over them: the scene of
    /// the window, the web page and its recordings.
    pub fn draw_model(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        bind: &wgpu::BindGroup,
        positions: &wgpu::Buffer,
        mesh: &MeshBuffers,
        lines: &[(wgpu::Buffer, u32); 4],
        shown: [bool; 4],
    ) {
        self.draw(pass, bind, positions, mesh);
        self.draw_lines(pass, bind, positions, lines, shown);
    }

    /// Records the edge lines of the kinds shown (0 mountain, 1 valley, 2 facet, 3 border and
    /// cuts): `lines[k]` is kind k's index buffer (vertex pairs) and its length.
    pub fn draw_lines(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        bind: &wgpu::BindGroup,
        positions: &wgpu::Buffer,
        lines: &[(wgpu::Buffer, u32); 4],
        shown: [bool; 4],
    ) {
        for (k, (buf, count)) in lines.iter().enumerate() {
            if shown[k] && *count > 0 {
                pass.set_pipeline(&self.lines[k]);
                pass.set_bind_group(0, bind, &[]);
                pass.set_vertex_buffer(0, positions.slice(..));
                pass.set_index_buffer(buf.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..*count, 0, 0..1);
            }
        }
    }
}

/// A pipeline over the render bind group layout: `vs`/`fs` of `module`, [`SAMPLES`]× MSAA,
/// depth test. `line_kind` `None`: the faces (positions and colours as vertex buffers 0 and 1,
/// writing depth); `Some(k)`: edge lines of kind `k` (positions only; they only test depth,
/// to draw over their faces).
pub fn pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::BindGroupLayout,
    format: wgpu::TextureFormat,
    topology: wgpu::PrimitiveTopology,
    line_kind: Option<u32>,
) -> wgpu::RenderPipeline {
    let faces = line_kind.is_none();
    let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("render"),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    let node = |location| wgpu::VertexBufferLayout {
        array_stride: NODE_STRIDE,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: match location {
            0 => &[wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Float32x4,
                offset: 0,
                shader_location: 0,
            }],
            _ => &[wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Float32x4,
                offset: 0,
                shader_location: 1,
            }],
        },
    };
    let buffers = [Some(node(0)), Some(node(1))];
    let constants = [("KIND", line_kind.unwrap_or(0) as f64)];
    let options = wgpu::PipelineCompilationOptions {
        constants: if faces { &[] } else { &constants },
        ..Default::default()
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(if faces { "faces" } else { "lines" }),
        layout: Some(&pl),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs"),
            compilation_options: options.clone(),
            buffers: if faces { &buffers } else { &buffers[..1] },
        },
        primitive: wgpu::PrimitiveState {
            topology,
            front_face: wgpu::FrontFace::Ccw,
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH,
            depth_write_enabled: Some(faces),
            depth_compare: Some(if faces {
                wgpu::CompareFunction::Less
            } else {
                wgpu::CompareFunction::LessEqual
            }),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: SAMPLES,
            ..Default::default()
        },
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some("fs"),
            compilation_options: options,
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// Buffers for one mesh.
pub struct MeshBuffers {
    /// Triangle indices.
    pub indices: wgpu::Buffer,
    /// How many.
    pub count: u32,
    /// Node colours (`vec4<f32>`).
    pub colors: wgpu::Buffer,
}

impl MeshBuffers {
    /// Uploads triangles and colours (white when none are given).
    pub fn new(
        device: &wgpu::Device,
        triangles: &[[usize; 3]],
        nodes: usize,
        colors: Option<&[[f32; 3]]>,
    ) -> MeshBuffers {
        let idx: Vec<u32> = triangles.iter().flatten().map(|&i| i as u32).collect();
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&idx),
            usage: wgpu::BufferUsages::INDEX,
        });
        let cols: Vec<[f32; 4]> = match colors {
            Some(c) => c.iter().map(|c| [c[0], c[1], c[2], 1.0]).collect(),
            None => vec![[1.0; 4]; nodes.max(1)],
        };
        let colors = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("colors"),
            contents: bytemuck::cast_slice(&cols),
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        });
        MeshBuffers {
            indices,
            count: idx.len() as u32,
            colors,
        }
    }
}

/// What to render offscreen.
pub struct Scene<'a> {
    /// Node positions (model units).
    pub positions: &'a [[f32; 3]],
    /// Triangles.
    pub triangles: &'a [[usize; 3]],
    /// Per-node colours (strain mode), or `None` for the paper's two sides.
    pub colors: Option<&'a [[f32; 3]]>,
    /// Camera.
    pub view: View,
    /// Width and height.
    pub size: (u32, u32),
}

/// Multisampled colour and depth targets of a size.
pub fn targets(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
    (w, h): (u32, u32),
) -> (wgpu::TextureView, wgpu::TextureView) {
    let make = |format, label| {
        device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: SAMPLES,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&Default::default())
    };
    (make(format, "msaa"), make(DEPTH, "depth"))
}

/// Renders a scene headless and returns RGBA8 pixels, rows top to bottom (the camera
/// fitted to the scene's points).
pub fn render_offscreen(scene: &Scene) -> Result<Vec<u8>, RenderError> {
    let mut cam = Camera::for_view(scene.view, scene.positions);
    cam.fit(scene.positions, scene.size.0 as f32 / scene.size.1 as f32);
    Offscreen::new()?.render(scene, &cam)
}

/// A headless renderer kept for many images (an animation's frames): one device, one
/// pipeline.
pub struct Offscreen {
    ctx: gpu_solver::GpuContext,
    renderer: Renderer,
}

impl Offscreen {
    /// Opens a device (any adapter, software ones included) and builds the pipeline.
    pub fn new() -> Result<Offscreen, RenderError> {
        let ctx = gpu_solver::GpuContext::new()?;
        let renderer = Renderer::new(&ctx.device, wgpu::TextureFormat::Rgba8Unorm);
        Ok(Offscreen { ctx, renderer })
    }

    /// Renders `scene` seen by `cam` (its `view` is not used: the camera is given) into RGBA8
    /// pixels, rows top to bottom.
    pub fn render(&mut self, scene: &Scene, cam: &Camera) -> Result<Vec<u8>, RenderError> {
        let device = &self.ctx.device;
        let format = wgpu::TextureFormat::Rgba8Unorm;
        let (w, h) = scene.size;
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("camera"),
            contents: bytemuck::bytes_of(&cam.uniform(w as f32 / h as f32, scene.colors.is_some())),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let pos: Vec<[f32; 4]> = scene
            .positions
            .iter()
            .map(|p| [p[0], p[1], p[2], 0.0])
            .collect();
        let positions = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("positions"),
            contents: bytemuck::cast_slice(&pos),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let mesh = MeshBuffers::new(device, scene.triangles, scene.positions.len(), scene.colors);
        let bind = self.renderer.bind(device, &uniform);
        let resolve = capture_target(device, format, (w, h));
        let resolve_view = resolve.create_view(&Default::default());
        let (msaa, depth) = targets(device, format, (w, h));
        let mut enc = device.create_command_encoder(&Default::default());
        {
            let mut pass = scene_pass(&mut enc, &msaa, &depth, &resolve_view);
            self.renderer.draw(&mut pass, &bind, &positions, &mesh);
        }
        let (readback, row) = copy_to_readback(device, &mut enc, &resolve, (w, h));
        self.ctx.queue.submit([enc.finish()]);
        read_rows(device, &readback, w, h, row)
    }
}

/// A render pass that clears the multisampled colour and depth targets to the background and
/// resolves into `target`: the scene pass of every render, offscreen or in the window.
pub fn scene_pass<'e>(
    enc: &'e mut wgpu::CommandEncoder,
    msaa: &wgpu::TextureView,
    depth: &wgpu::TextureView,
    target: &wgpu::TextureView,
) -> wgpu::RenderPass<'e> {
    let [r, g, b] = BACKGROUND;
    enc.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("scene"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: msaa,
            depth_slice: None,
            resolve_target: Some(target),
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                store: wgpu::StoreOp::Discard,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(1.0),
                store: wgpu::StoreOp::Discard,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// A single-sample texture to resolve a frame into and copy out of.
pub fn capture_target(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
    (w, h): (u32, u32),
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some("capture"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        // Sampled too: the web page shows its view texture through egui.
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    })
}

/// The bytes of one row of a 4-byte-per-pixel image `w` wide in a copy to a buffer (padded to
/// wgpu's row alignment).
pub fn padded_row(w: u32) -> u32 {
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    (w * 4).div_ceil(align) * align
}

/// Records a copy of a 4-byte-per-pixel texture into a new mappable buffer; returns it and
/// its padded row length.
pub fn copy_to_readback(
    device: &wgpu::Device,
    enc: &mut wgpu::CommandEncoder,
    tex: &wgpu::Texture,
    (w, h): (u32, u32),
) -> (wgpu::Buffer, u32) {
    let row = padded_row(w);
    let buf = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: (row * h) as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    copy_image(enc, tex, &buf, 0, (w, h));
    (buf, row)
}

/// Records a copy of a 4-byte-per-pixel texture `(w, h)` into `buf` at `offset`, rows
/// [`padded_row`] apart.
pub fn copy_image(
    enc: &mut wgpu::CommandEncoder,
    tex: &wgpu::Texture,
    buf: &wgpu::Buffer,
    offset: u64,
    (w, h): (u32, u32),
) {
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture: tex,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: buf,
            layout: wgpu::TexelCopyBufferLayout {
                offset,
                bytes_per_row: Some(padded_row(w)),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
}

/// Maps a readback buffer and strips the row padding.
pub fn read_rows(
    device: &wgpu::Device,
    buf: &wgpu::Buffer,
    w: u32,
    h: u32,
    row: u32,
) -> Result<Vec<u8>, RenderError> {
    let (tx, rx) = std::sync::mpsc::channel();
    buf.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    rx.recv()
        .map_err(|e| RenderError::Readback(e.to_string()))?
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    let data = buf
        .get_mapped_range(..)
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    let mut out = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h as usize {
        let start = y * row as usize;
        out.extend_from_slice(&data[start..start + (w * 4) as usize]);
    }
    drop(data);
    buf.unmap();
    Ok(out)
}

/// Encodes RGBA8 pixels as a PNG.
pub fn encode_png(rgba: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, RenderError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header()?;
        writer.write_image_data(rgba)?;
    }
    Ok(out)
}
