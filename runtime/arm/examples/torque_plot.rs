//! Writes `docs/kinematics-torque.svg`: the joint torques and the cost density along the
//! planned path of issue 8's acceptance move, against the straight joint-space path.
//!
//! `cargo run -p ccl-arm --example torque_plot [OUTPUT.svg]`

use std::fmt::Write as _;
use std::path::PathBuf;

use ccl_arm::kinematics::gravity_torques;
use ccl_arm::planner::{linear_path, step_length};
use ccl_arm::{ArmModel, Payload, Planner};
use nalgebra::Vector4;

/// One plotted series: points in data units, colour, dashed or not, legend label.
struct Series {
    points: Vec<(f64, f64)>,
    colour: &'static str,
    dashed: bool,
    label: String,
}

/// A rectangular plot area with data ranges.
struct Panel {
    top: f64,
    height: f64,
    y_min: f64,
    y_max: f64,
    y_label: &'static str,
}

const WIDTH: f64 = 760.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 170.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out: PathBuf = std::env::args().nth(1).map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/kinematics-torque.svg"),
        PathBuf::from,
    );
    let model = ArmModel::default();
    let from = Vector4::new(0.0, 60.0, -120.0, -30.0);
    let to = Vector4::new(60.0, 20.0, -40.0, -70.0);
    let plan = Planner::default().plan(&from, &to, Payload::Truss)?;
    let straight = linear_path(&from, &to, 0.5);
    println!(
        "planned cost {:.4}, straight cost {:.4} ({:.1}% lower), max torque {:.4} / {:.4} N m, {} waypoints",
        plan.cost,
        plan.linear_cost,
        100.0 * (1.0 - plan.cost / plan.linear_cost),
        plan.max_torque,
        plan.linear_max_torque,
        plan.path.len()
    );

    let progress = |path: &[Vector4<f64>]| -> Vec<f64> {
        let mut s = vec![0.0];
        for w in path.windows(2) {
            s.push(s[s.len() - 1] + step_length(&w[0], &w[1]));
        }
        s
    };
    let (sp, sl) = (progress(&plan.path), progress(&straight));
    let x_max = sp[sp.len() - 1].max(sl[sl.len() - 1]);
    let torque = |path: &[Vector4<f64>], s: &[f64], j: usize| -> Vec<(f64, f64)> {
        path.iter().zip(s).map(|(q, &x)| (x, gravity_torques(&model, q, Payload::Truss)[j])).collect()
    };
    let density = |path: &[Vector4<f64>], s: &[f64]| -> Vec<(f64, f64)> {
        path.iter().zip(s).map(|(q, &x)| (x, gravity_torques(&model, q, Payload::Truss).norm_squared())).collect()
    };
    let colours = ["#1f77b4", "#d62728", "#2ca02c"];
    let names = ["shoulder", "elbow", "wrist"];
    let mut torques = Vec::new();
    for j in 0..3 {
        torques.push(Series {
            points: torque(&plan.path, &sp, j + 1),
            colour: colours[j],
            dashed: false,
            label: format!("{} planned", names[j]),
        });
        torques.push(Series {
            points: torque(&straight, &sl, j + 1),
            colour: colours[j],
            dashed: true,
            label: format!("{} straight", names[j]),
        });
    }
    let limit = model.torque_limit_nm;
    torques.push(Series {
        points: vec![(0.0, limit), (x_max, limit)],
        colour: "#777777",
        dashed: true,
        label: format!("limit {limit} N m"),
    });
    let costs = vec![
        Series {
            points: density(&plan.path, &sp),
            colour: "#000000",
            dashed: false,
            label: format!("planned, cost {:.2}", plan.cost),
        },
        Series {
            points: density(&straight, &sl),
            colour: "#000000",
            dashed: true,
            label: format!("straight, cost {:.2}", plan.linear_cost),
        },
    ];

    let mut svg = String::new();
    let height = 620.0;
    writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}" viewBox="0 0 {WIDTH} {height}" font-family="sans-serif" font-size="12">"#
    )?;
    writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#)?;
    writeln!(
        svg,
        r#"<text x="{}" y="22" font-size="15" text-anchor="middle">Acceptance move (0,60,-120,-30) to (60,20,-40,-70) carrying a truss</text>"#,
        WIDTH / 2.0
    )?;
    let top = Panel { top: 40.0, height: 290.0, y_min: -0.1, y_max: 0.7, y_label: "static torque (N m)" };
    let bottom = Panel { top: 380.0, height: 190.0, y_min: 0.0, y_max: 0.4, y_label: "sum of tau^2 (N^2 m^2)" };
    draw(&mut svg, &top, x_max, &torques)?;
    draw(&mut svg, &bottom, x_max, &costs)?;
    writeln!(
        svg,
        r#"<text x="{}" y="{}" text-anchor="middle">path progress: cumulative largest joint change (deg)</text>"#,
        LEFT + (WIDTH - LEFT - RIGHT) / 2.0,
        height - 12.0
    )?;
    writeln!(svg, "</svg>")?;
    std::fs::write(&out, svg)?;
    println!("wrote {}", out.display());
    Ok(())
}

/// Draws axes, grid, series and legend of one panel.
fn draw(svg: &mut String, p: &Panel, x_max: f64, series: &[Series]) -> std::fmt::Result {
    let w = WIDTH - LEFT - RIGHT;
    let sx = |x: f64| LEFT + x / x_max * w;
    let sy = |y: f64| p.top + (p.y_max - y) / (p.y_max - p.y_min) * p.height;
    let bottom = p.top + p.height;
    writeln!(svg, r##"<rect x="{LEFT}" y="{}" width="{w}" height="{}" fill="none" stroke="#000"/>"##, p.top, p.height)?;
    // Five horizontal and x ticks every 20 degrees.
    for k in 0..=4 {
        let y = p.y_min + (p.y_max - p.y_min) * f64::from(k) / 4.0;
        writeln!(
            svg,
            r##"<line x1="{LEFT}" x2="{}" y1="{y1:.1}" y2="{y1:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{y:.2}</text>"##,
            LEFT + w,
            LEFT - 6.0,
            sy(y) + 4.0,
            y1 = sy(y)
        )?;
    }
    let mut x = 0.0;
    while x <= x_max + 1e-9 {
        writeln!(
            svg,
            r##"<line x1="{x1:.1}" x2="{x1:.1}" y1="{}" y2="{bottom}" stroke="#ddd"/><text x="{x1:.1}" y="{}" text-anchor="middle">{x:.0}</text>"##,
            p.top,
            bottom + 15.0,
            x1 = sx(x)
        )?;
        x += 20.0;
    }
    writeln!(
        svg,
        r#"<text transform="translate(18 {}) rotate(-90)" text-anchor="middle">{}</text>"#,
        p.top + p.height / 2.0,
        p.y_label
    )?;
    for (i, s) in series.iter().enumerate() {
        let pts: Vec<String> = s.points.iter().map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y))).collect();
        let dash = if s.dashed { r#" stroke-dasharray="6 4""# } else { "" };
        writeln!(
            svg,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.8"{dash}/>"#,
            pts.join(" "),
            s.colour
        )?;
        let ly = p.top + 14.0 + 18.0 * i as f64;
        let lx = LEFT + w + 12.0;
        writeln!(
            svg,
            r#"<line x1="{lx}" x2="{}" y1="{ly}" y2="{ly}" stroke="{}" stroke-width="1.8"{dash}/><text x="{}" y="{}">{}</text>"#,
            lx + 24.0,
            s.colour,
            lx + 30.0,
            ly + 4.0,
            s.label
        )?;
    }
    Ok(())
}
