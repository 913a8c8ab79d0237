//! Small additions for the app facade: forgetting a paired module, a plot as PNG bytes.
//! (Kept apart from `db.rs` and `plot.rs`, which another change restructures.)

use crate::db::Database;
use crate::error::{Error, StorageResult};
use crate::model::Track;
use crate::plot::{draw, register_font, title_of, SIZE_PX};
use plotters::prelude::*;

impl Database {
    /// Forgets a paired module (by its 16-hex-digit device id). Its trips are kept (their
    /// device reference is cleared; the device info snapshot stays with each trip). Returns
    /// false when no such module was paired.
    pub fn forget_device(&mut self, device_id: &str) -> StorageResult<bool> {
        let n = self.write(|tx| {
            tx.execute("DELETE FROM devices WHERE device_id = ?1", [device_id])
                .map_err(Error::from)
        })?;
        Ok(n > 0)
    }
}

/// Draws the track as a PNG image held in memory (the same picture as
/// [`crate::plot::plot_to_file`] writes to a `.png`).
pub fn plot_png_bytes(track: &Track) -> StorageResult<Vec<u8>> {
    register_font();
    let (w, h) = SIZE_PX;
    let mut rgb = vec![0u8; (w as usize) * (h as usize) * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE_PX).into_drawing_area();
        draw(root, track, &title_of(track)).map_err(|e| Error::Plot(e.to_string()))?;
    }
    let img = image::RgbImage::from_raw(w, h, rgb)
        .ok_or_else(|| Error::Plot("bitmap buffer has the wrong size".to_owned()))?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| Error::Plot(format!("PNG encoding: {e}")))?;
    Ok(out.into_inner())
}
