//! Animated GIF: each rendered frame quantised to its own 256-colour palette (NeuQuant over
//! the frame's pixels, so the palette is the model's shading and the background), looping.

/// The GIF of `frames` (RGBA8, `size` each) at `fps` frames per second.
pub fn encode(frames: &[Vec<u8>], (w, h): (u32, u32), fps: f64) -> Result<Vec<u8>, String> {
    let (w16, h16) = (
        u16::try_from(w).map_err(|_| format!("a GIF is at most 65535 wide, not {w}"))?,
        u16::try_from(h).map_err(|_| format!("a GIF is at most 65535 high, not {h}"))?,
    );
    let mut out = Vec::new();
    {
        let mut enc = ::gif::Encoder::new(&mut out, w16, h16, &[]).map_err(|e| e.to_string())?;
        enc.set_repeat(::gif::Repeat::Infinite)
            .map_err(|e| e.to_string())?;
        // GIF delays are in hundredths of a second.
        let delay = (100.0 / fps).round().clamp(1.0, 65535.0) as u16;
        for rgba in frames {
            if rgba.len() != 4 * w as usize * h as usize {
                return Err(format!("a frame has {} bytes, not {w}×{h}×4", rgba.len()));
            }
            let mut px = rgba.clone();
            let mut f = ::gif::Frame::from_rgba_speed(w16, h16, &mut px, 10);
            f.delay = delay;
            enc.write_frame(&f).map_err(|e| e.to_string())?;
        }
    }
    Ok(out)
}
