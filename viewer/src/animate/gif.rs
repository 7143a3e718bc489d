//! Animated GIF: one 256-colour palette for the whole animation, chosen by NeuQuant from a
//! sample of every frame's pixels (so it holds the model's shades and the background, as
//! they occur over the fold), each pixel mapped to its nearest palette entry (remembered per
//! colour in a 2²⁴-entry table: a render has few distinct colours, met again and again),
//! looping.

/// Pixels sampled per frame for the palette (NeuQuant's cost grows with the sample).
const SAMPLES_PER_FRAME: usize = 8_000;

/// Not yet looked up, in the colour table.
const UNSEEN: u16 = u16::MAX;

/// The GIF of `frames` (RGBA8, `size` each) at `fps` frames per second.
pub fn encode(frames: &[Vec<u8>], (w, h): (u32, u32), fps: f64) -> Result<Vec<u8>, String> {
    let (w16, h16) = (
        u16::try_from(w).map_err(|_| format!("a GIF is at most 65535 wide, not {w}"))?,
        u16::try_from(h).map_err(|_| format!("a GIF is at most 65535 high, not {h}"))?,
    );
    let px = w as usize * h as usize;
    if let Some(f) = frames.iter().find(|f| f.len() != 4 * px) {
        return Err(format!("a frame has {} bytes, not {w}×{h}×4", f.len()));
    }
    // The sample: evenly spaced pixels of every frame.
    let step = (px / SAMPLES_PER_FRAME).max(1);
    let mut sample = Vec::with_capacity(frames.len() * 4 * px.div_ceil(step));
    for f in frames {
        for p in f.chunks_exact(4).step_by(step) {
            sample.extend_from_slice(&[p[0], p[1], p[2], 255]);
        }
    }
    let nq = color_quant::NeuQuant::new(10, 256, &sample);
    let palette = nq.color_map_rgb();
    let mut out = Vec::new();
    {
        let mut enc =
            ::gif::Encoder::new(&mut out, w16, h16, &palette).map_err(|e| e.to_string())?;
        enc.set_repeat(::gif::Repeat::Infinite)
            .map_err(|e| e.to_string())?;
        // GIF delays are in hundredths of a second.
        let delay = (100.0 / fps).round().clamp(1.0, 65535.0) as u16;
        let mut table = vec![UNSEEN; 1 << 24];
        for rgba in frames {
            let indices: Vec<u8> = rgba
                .chunks_exact(4)
                .map(|p| {
                    let key = (p[0] as usize) << 16 | (p[1] as usize) << 8 | p[2] as usize;
                    if table[key] == UNSEEN {
                        table[key] = nq.index_of(&[p[0], p[1], p[2], 255]) as u16;
                    }
                    table[key] as u8
                })
                .collect();
            let mut f = ::gif::Frame::from_indexed_pixels(w16, h16, indices, None);
            f.delay = delay;
            enc.write_frame(&f).map_err(|e| e.to_string())?;
        }
    }
    Ok(out)
}
