//! SVG text of a laid-out drawing, in the shape svgwrite (profile "full") produces.

use super::layout::{Drawing, PathCmd, PANEL_FILL};
use crate::json::py_float_repr as f;
use std::fmt::Write;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

impl Drawing {
    pub fn to_svg(&self) -> String {
        let mut s = String::with_capacity(4096);
        s.push_str("<?xml version=\"1.0\" encoding=\"utf-8\" ?>\n");
        let _ = writeln!(
            s,
            "<svg baseProfile=\"full\" height=\"{}px\" version=\"1.1\" width=\"{}px\" xmlns=\"http://www.w3.org/2000/svg\" xmlns:ev=\"http://www.w3.org/2001/xml-events\" xmlns:xlink=\"http://www.w3.org/1999/xlink\">",
            f(self.height),
            f(self.width)
        );
        s.push_str("  <defs />\n");
        for p in &self.panels {
            let mut d = String::new();
            for c in &p.path {
                match c {
                    PathCmd::Move(a) => write!(d, "M {},{} ", f(a.x), f(a.y)),
                    PathCmd::Line(a) => write!(d, "L {},{} ", f(a.x), f(a.y)),
                    PathCmd::Quad(c, a) => write!(d, "Q {},{} {},{} ", f(c.x), f(c.y), f(a.x), f(a.y)),
                    PathCmd::Cubic(c, e, a) => {
                        write!(d, "C {},{} {},{} {},{} ", f(c.x), f(c.y), f(e.x), f(e.y), f(a.x), f(a.y))
                    }
                }
                .expect("writing to a String cannot fail");
            }
            d.push('z');
            let [r, g, b] = PANEL_FILL;
            let _ = writeln!(s, "  <path d=\"{d}\" fill=\"rgb({r},{g},{b})\" stroke=\"black\" />");
            for l in &p.labels {
                let [r, g, b] = l.rgb;
                let _ = writeln!(
                    s,
                    "  <text fill=\"rgb({r},{g},{b})\" font-size=\"{}\" x=\"{}\" y=\"{}\">{}</text>",
                    l.size_px,
                    f(l.at.x),
                    f(l.at.y),
                    escape(&l.text)
                );
            }
        }
        s.push_str("</svg>\n");
        s
    }
}
