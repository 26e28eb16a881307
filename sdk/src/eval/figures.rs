//! Figures a person can look at: side-by-side comparisons of the ground
//! truth and each filter with FLIP heat maps, and error-vs-level plots.
//! Text is drawn with the public-domain 8x8 bitmap font of `font8x8`.

use font8x8::{UnicodeFonts, BASIC_FONTS};
use image::{Rgb, RgbImage};

use super::FilterReport;

const BACKGROUND: Rgb<u8> = Rgb([255, 255, 255]);
const INK: Rgb<u8> = Rgb([20, 20, 20]);
/// Line colors of the plot, one per filter (cycled).
const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
];

/// Writes `text` with its top-left corner at (x, y), each font pixel `scale` pixels.
pub fn draw_text(img: &mut RgbImage, x: i64, y: i64, scale: i64, color: Rgb<u8>, text: &str) {
    for (i, ch) in text.chars().enumerate() {
        let Some(glyph) = BASIC_FONTS.get(ch) else {
            continue;
        };
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 1 {
                    let (px, py) = (x + (i as i64 * 8 + col) * scale, y + row as i64 * scale);
                    fill_rect(img, px, py, scale, scale, color);
                }
            }
        }
    }
}

fn fill_rect(img: &mut RgbImage, x: i64, y: i64, w: i64, h: i64, color: Rgb<u8>) {
    for py in y.max(0)..(y + h).min(img.height() as i64) {
        for px in x.max(0)..(x + w).min(img.width() as i64) {
            img.put_pixel(px as u32, py as u32, color);
        }
    }
}

fn draw_line(
    img: &mut RgbImage,
    (x0, y0): (f64, f64),
    (x1, y1): (f64, f64),
    width: i64,
    color: Rgb<u8>,
) {
    let steps = ((x1 - x0).abs().max((y1 - y0).abs()) as usize).max(1);
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (x, y) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
        fill_rect(
            img,
            x as i64 - width / 2,
            y as i64 - width / 2,
            width,
            width,
            color,
        );
    }
}

/// Copies `src` (RGB8, `w x h`) into `img` at (x, y), each pixel `scale` pixels.
fn blit(img: &mut RgbImage, src: &[u8], w: u32, h: u32, x: i64, y: i64, scale: i64) {
    for sy in 0..h as i64 {
        for sx in 0..w as i64 {
            let i = ((sy * w as i64 + sx) * 3) as usize;
            fill_rect(
                img,
                x + sx * scale,
                y + sy * scale,
                scale,
                scale,
                Rgb([src[i], src[i + 1], src[i + 2]]),
            );
        }
    }
}

/// One row of labelled panels: `panels` are (label, RGB8 pixels) of `w x h`
/// images, shown side by side, magnified to about 256 pixels tall; a second
/// row holds `heat` maps under all panels but the first.
pub fn side_by_side(
    title: &str,
    w: u32,
    h: u32,
    panels: &[(String, Vec<u8>)],
    heat: &[Vec<u8>],
) -> RgbImage {
    let scale = (256 / h.max(1)).clamp(1, 16) as i64;
    let (pw, ph) = (w as i64 * scale, h as i64 * scale);
    let (gap, label) = (8i64, 28i64);
    let rows = if heat.is_empty() { 1 } else { 2 };
    let width = (panels.len() as i64 * (pw + gap) + gap).max(8 * 2 * title.len() as i64 + 2 * gap);
    let height = label + rows * (ph + label) + gap;
    let mut img = RgbImage::from_pixel(width as u32, height as u32, BACKGROUND);
    draw_text(&mut img, gap, 6, 2, INK, title);
    for (i, (name, pixels)) in panels.iter().enumerate() {
        let x = gap + i as i64 * (pw + gap);
        draw_text(&mut img, x, label + 6, 2, INK, name);
        blit(&mut img, pixels, w, h, x, 2 * label, scale);
    }
    for (i, pixels) in heat.iter().enumerate() {
        let x = gap + (i as i64 + 1) * (pw + gap);
        draw_text(&mut img, x, 2 * label + ph + 6, 2, INK, "FLIP");
        blit(&mut img, pixels, w, h, x, 3 * label + ph, scale);
    }
    img
}

/// The chosen metric of every filter against the level, one line each.
pub fn error_plot(
    title: &str,
    reports: &[FilterReport],
    metric: fn(&super::Metrics) -> f64,
    metric_name: &str,
) -> RgbImage {
    let series: Vec<(String, Vec<(f64, f64)>)> = reports
        .iter()
        .map(|r| {
            (
                r.filter.clone(),
                r.levels
                    .iter()
                    .map(|l| (l.level as f64, metric(&l.metrics)))
                    .collect(),
            )
        })
        .collect();
    line_plot(title, "level", metric_name, &series)
}

/// A line plot of named series of (x, y) points, with axes, ticks and a legend.
pub fn line_plot(
    title: &str,
    x_name: &str,
    y_name: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> RgbImage {
    let (w, h) = (720i64, 480i64);
    let (left, right, top, bottom) = (90i64, 170i64, 50i64, 60i64);
    let mut img = RgbImage::from_pixel(w as u32, h as u32, BACKGROUND);
    draw_text(&mut img, left, 14, 2, INK, title);
    let points = || series.iter().flat_map(|(_, p)| p.iter().copied());
    let (x0, x1) = points().fold((f64::MAX, f64::MIN), |(lo, hi), (x, _)| {
        (lo.min(x), hi.max(x))
    });
    let (x0, x1) = if x1 > x0 {
        (x0, x1)
    } else {
        (x0 - 1.0, x0 + 1.0)
    };
    let max = points()
        .map(|(_, y)| y)
        .filter(|y| y.is_finite())
        .fold(0.0f64, f64::max)
        .max(1e-12)
        * 1.1;
    let (pw, ph) = ((w - left - right) as f64, (h - top - bottom) as f64);
    let at = |x: f64, y: f64| {
        (
            left as f64 + pw * (x - x0) / (x1 - x0),
            top as f64 + ph * (1.0 - y / max),
        )
    };
    draw_line(
        &mut img,
        (left as f64, top as f64),
        (left as f64, (h - bottom) as f64),
        2,
        INK,
    );
    draw_line(
        &mut img,
        (left as f64, (h - bottom) as f64),
        ((w - right) as f64, (h - bottom) as f64),
        2,
        INK,
    );
    for t in 0..=4 {
        let x = x0 + (x1 - x0) * t as f64 / 4.0;
        let (px, py) = at(x, 0.0);
        draw_line(&mut img, (px, py), (px, py + 6.0), 2, INK);
        let label = if (x - x.round()).abs() < 1e-9 {
            format!("{x:.0}")
        } else {
            format!("{x:.2}")
        };
        draw_text(
            &mut img,
            px as i64 - 4 * label.len() as i64,
            py as i64 + 10,
            1,
            INK,
            &label,
        );
        let v = max * t as f64 / 4.0;
        let (qx, qy) = at(x0, v);
        draw_line(&mut img, (qx - 6.0, qy), (qx, qy), 2, INK);
        draw_text(&mut img, 8, qy as i64 - 4, 1, INK, &format!("{:.3}", v));
    }
    draw_text(
        &mut img,
        left + pw as i64 / 2 - 8 * x_name.len() as i64,
        h - 24,
        2,
        INK,
        x_name,
    );
    draw_text(&mut img, 8, top - 20, 1, INK, y_name);
    for (i, (name, pts)) in series.iter().enumerate() {
        let c = Rgb(PALETTE[i % PALETTE.len()]);
        let pixels: Vec<(f64, f64)> = pts
            .iter()
            .filter(|(_, y)| y.is_finite())
            .map(|&(x, y)| at(x, y))
            .collect();
        for p in pixels.windows(2) {
            draw_line(&mut img, p[0], p[1], 2, c);
        }
        if pixels.len() <= 64 {
            for &(x, y) in &pixels {
                fill_rect(&mut img, x as i64 - 4, y as i64 - 4, 9, 9, c);
            }
        }
        let ly = top + 10 + i as i64 * 22;
        fill_rect(&mut img, w - right + 16, ly, 18, 12, c);
        draw_text(&mut img, w - right + 40, ly + 2, 1, INK, name);
    }
    img
}
