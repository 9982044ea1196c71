//! VTK time series of a run: per frame, `elements_NNNNNN.vtu` (one vertex per
//! element with displacement, rotation, mean damage and virial stress) and
//! `bonds_NNNNNN.vtu` (one line per bond with its damage), listed with their
//! times in `series.pvd` for ParaView. Every file is written atomically.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use dem_solver::Simulation;

use crate::output::write_atomic;

/// A named data array: `components` values per entry.
pub struct Field<'a> {
    /// Array name.
    pub name: &'a str,
    /// Values per point or cell.
    pub components: usize,
    /// Flat values.
    pub values: &'a [f64],
}

/// Writes an unstructured grid of points and cells (ASCII VTU).
/// `cells` gives each cell's point ids; `cell_type` is the VTK type of all
/// cells (1 vertex, 3 line).
pub fn write_vtu(
    path: &Path,
    points: &[[f64; 3]],
    cells: &[Vec<u64>],
    cell_type: u8,
    point_data: &[Field],
    cell_data: &[Field],
) -> std::io::Result<()> {
    let mut s = String::with_capacity(64 * (points.len() + cells.len()));
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">",
        points.len(),
        cells.len()
    );
    for (tag, fields) in [("PointData", point_data), ("CellData", cell_data)] {
        let _ = writeln!(s, "<{tag}>");
        for f in fields {
            let _ = writeln!(
                s,
                "<DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"ascii\">",
                f.name, f.components
            );
            push_values(&mut s, f.values);
            s.push_str("</DataArray>\n");
        }
        let _ = writeln!(s, "</{tag}>");
    }
    s.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    let flat: Vec<f64> = points.iter().flatten().copied().collect();
    push_values(&mut s, &flat);
    s.push_str("</DataArray>\n</Points>\n<Cells>\n");
    s.push_str("<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for c in cells {
        for id in c {
            let _ = write!(s, "{id} ");
        }
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    let mut off = 0usize;
    for c in cells {
        off += c.len();
        let _ = write!(s, "{off} ");
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in cells {
        let _ = write!(s, "{cell_type} ");
    }
    s.push_str("\n</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

fn push_values(s: &mut String, values: &[f64]) {
    for (k, v) in values.iter().enumerate() {
        // VTK readers do not take inf/NaN spelled the Rust way.
        let v = if v.is_finite() { *v } else { 0.0 };
        let _ = write!(s, "{v:e}");
        s.push(if k % 9 == 8 { '\n' } else { ' ' });
    }
    s.push('\n');
}

/// The frames written so far, rewritten into `series.pvd` after each frame.
pub struct VtkSeries {
    dir: PathBuf,
    frames: Vec<(f64, String, String)>,
}

impl VtkSeries {
    /// A series in `dir`.
    pub fn new(dir: &Path) -> Self {
        VtkSeries {
            dir: dir.to_path_buf(),
            frames: Vec::new(),
        }
    }

    /// A series whose first frames were written before a checkpoint.
    pub fn resume(dir: &Path, frames: Vec<(f64, String, String)>) -> Self {
        VtkSeries {
            dir: dir.to_path_buf(),
            frames,
        }
    }

    /// The frames written: (time, elements file, bonds file).
    pub fn frames(&self) -> &[(f64, String, String)] {
        &self.frames
    }

    /// Frames written.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True before the first frame.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Writes the current state of `sim` as a frame at time `t`.
    pub fn frame(&mut self, sim: &Simulation, t: f64) -> std::io::Result<()> {
        let k = self.frames.len();
        let el_name = format!("elements_{k:06}.vtu");
        let bond_name = format!("bonds_{k:06}.vtu");
        let f = sim.element_fields();
        let points: Vec<[f64; 3]> = f.position.iter().map(|p| p.to_array()).collect();
        let vertices: Vec<Vec<u64>> = (0..points.len() as u64).map(|i| vec![i]).collect();
        let disp: Vec<f64> = f.displacement.iter().flat_map(|v| v.to_array()).collect();
        let rot: Vec<f64> = f.rotation.iter().flat_map(|v| v.to_array()).collect();
        let stress: Vec<f64> = f
            .stress
            .iter()
            .flat_map(|m| m.transpose().to_cols_array())
            .collect();
        let stress_yy: Vec<f64> = f.stress.iter().map(|m| m.y_axis.y).collect();
        write_vtu(
            &self.dir.join(&el_name),
            &points,
            &vertices,
            1,
            &[
                Field {
                    name: "displacement",
                    components: 3,
                    values: &disp,
                },
                Field {
                    name: "rotation",
                    components: 3,
                    values: &rot,
                },
                Field {
                    name: "damage",
                    components: 1,
                    values: &f.damage,
                },
                Field {
                    name: "stress",
                    components: 9,
                    values: &stress,
                },
                Field {
                    name: "stress_yy",
                    components: 1,
                    values: &stress_yy,
                },
            ],
            &[],
        )?;
        let bonds = &sim.scene.bonds;
        let lines: Vec<Vec<u64>> = bonds
            .constant
            .iter()
            .map(|b| vec![b.i as u64, b.j as u64])
            .collect();
        let damage: Vec<f64> = bonds.history.iter().map(|s| s.damage).collect();
        write_vtu(
            &self.dir.join(&bond_name),
            &points,
            &lines,
            3,
            &[],
            &[Field {
                name: "damage",
                components: 1,
                values: &damage,
            }],
        )?;
        self.frames.push((t, el_name, bond_name));
        self.write_pvd()
    }

    fn write_pvd(&self) -> std::io::Result<()> {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
        );
        for (t, e, b) in &self.frames {
            let _ = writeln!(s, "<DataSet timestep=\"{t:e}\" part=\"0\" file=\"{e}\"/>");
            let _ = writeln!(s, "<DataSet timestep=\"{t:e}\" part=\"1\" file=\"{b}\"/>");
        }
        s.push_str("</Collection>\n</VTKFile>\n");
        write_atomic(&self.dir.join("series.pvd"), s.as_bytes())
    }
}
