//! VTK XML unstructured grids (`.vtu`) and time collections (`.pvd`).
//!
//! A [`Grid`] is points, cells (connectivity, offsets, VTK cell types, and
//! for polyhedra (type 42) their faces), and named point and cell arrays.
//! [`Grid::write`] writes it with every array inline as base64 binary
//! (a UInt64 byte count, then the little-endian values), the layout that
//! ParaView, VTK and meshio read. Values are written as they are: a NaN
//! stays a NaN.
//!
//! ```
//! use dem_io::vtu::{Array, Grid, VERTEX};
//! let points = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
//! let mut grid = Grid::vertices(&points);
//! grid.point_data.push(Array::f64("damage", 1, &[0.0, 0.5]));
//! let mut out = Vec::new();
//! grid.write(&mut out).unwrap();
//! let text = String::from_utf8(out).unwrap();
//! assert!(text.contains("NumberOfPoints=\"2\" NumberOfCells=\"2\""));
//! assert_eq!(grid.types, vec![VERTEX; 2]);
//! ```

use std::fmt::Write as _;
use std::io::{self, Write};

use base64::Engine as _;

/// VTK cell type of a vertex.
pub const VERTEX: u8 = 1;
/// VTK cell type of a line (two points).
pub const LINE: u8 = 3;
/// VTK cell type of a polygon.
pub const POLYGON: u8 = 7;
/// VTK cell type of a polyhedron (its faces in [`Grid::faces`]).
pub const POLYHEDRON: u8 = 42;

/// The values of a data array.
#[derive(Clone, Copy, Debug)]
pub enum Values<'a> {
    /// `Float64`.
    F64(&'a [f64]),
    /// `Int64`.
    I64(&'a [i64]),
    /// `Int32`.
    I32(&'a [i32]),
    /// `UInt8`.
    U8(&'a [u8]),
}

impl Values<'_> {
    fn vtk_type(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::I64(_) => "Int64",
            Values::I32(_) => "Int32",
            Values::U8(_) => "UInt8",
        }
    }

    fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::I64(v) => v.len(),
            Values::I32(v) => v.len(),
            Values::U8(v) => v.len(),
        }
    }

    fn le_bytes(&self) -> Vec<u8> {
        match self {
            Values::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U8(v) => v.to_vec(),
        }
    }
}

/// A named data array: `components` values per point or cell, flat.
#[derive(Clone, Copy, Debug)]
pub struct Array<'a> {
    /// Its name in ParaView.
    pub name: &'a str,
    /// Values per entry (1 scalar, 3 vector, 9 tensor).
    pub components: usize,
    /// The values, `components` per entry.
    pub values: Values<'a>,
}

impl<'a> Array<'a> {
    /// A `Float64` array.
    pub fn f64(name: &'a str, components: usize, values: &'a [f64]) -> Self {
        Array {
            name,
            components,
            values: Values::F64(values),
        }
    }

    /// An `Int64` array.
    pub fn i64(name: &'a str, components: usize, values: &'a [i64]) -> Self {
        Array {
            name,
            components,
            values: Values::I64(values),
        }
    }

    /// An `Int32` array.
    pub fn i32(name: &'a str, components: usize, values: &'a [i32]) -> Self {
        Array {
            name,
            components,
            values: Values::I32(values),
        }
    }
}

/// An unstructured grid.
#[derive(Clone, Debug, Default)]
pub struct Grid<'a> {
    /// Point coordinates, `x y z` per point (m).
    pub points: &'a [f64],
    /// Point ids of the cells, cell after cell.
    pub connectivity: Vec<i64>,
    /// End of each cell in `connectivity`.
    pub offsets: Vec<i64>,
    /// VTK cell type of each cell ([`VERTEX`], [`LINE`], [`POLYGON`],
    /// [`POLYHEDRON`]).
    pub types: Vec<u8>,
    /// Polyhedra only: per cell, its face count, then per face its vertex
    /// count and point ids (`faces`), and the end of each cell's entry
    /// (`faceoffsets`).
    pub faces: Option<(Vec<i64>, Vec<i64>)>,
    /// Arrays per point.
    pub point_data: Vec<Array<'a>>,
    /// Arrays per cell.
    pub cell_data: Vec<Array<'a>>,
}

impl<'a> Grid<'a> {
    /// One vertex cell per point.
    pub fn vertices(points: &'a [f64]) -> Self {
        let n = points.len() / 3;
        Grid {
            points,
            connectivity: (0..n as i64).collect(),
            offsets: (1..=n as i64).collect(),
            types: vec![VERTEX; n],
            ..Grid::default()
        }
    }

    /// Cells of one type from their point ids, cell after cell (lines:
    /// two ids each; polygons: their vertices in order).
    pub fn cells<I: IntoIterator<Item = J>, J: IntoIterator<Item = i64>>(
        points: &'a [f64],
        cells: I,
        cell_type: u8,
    ) -> Self {
        let mut g = Grid {
            points,
            ..Grid::default()
        };
        for c in cells {
            g.connectivity.extend(c);
            g.offsets.push(g.connectivity.len() as i64);
            g.types.push(cell_type);
        }
        g
    }

    /// Writes the grid as a `.vtu` document.
    pub fn write(&self, w: &mut dyn Write) -> io::Result<()> {
        let n_points = self.points.len() / 3;
        let n_cells = self.types.len();
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        )?;
        writeln!(w, "  <UnstructuredGrid>")?;
        writeln!(
            w,
            "    <Piece NumberOfPoints=\"{n_points}\" NumberOfCells=\"{n_cells}\">"
        )?;
        writeln!(w, "      <Points>")?;
        data_array(w, &Array::f64("Points", 3, self.points))?;
        writeln!(w, "      </Points>")?;
        writeln!(w, "      <Cells>")?;
        data_array(w, &Array::i64("connectivity", 1, &self.connectivity))?;
        data_array(w, &Array::i64("offsets", 1, &self.offsets))?;
        let types = Array {
            name: "types",
            components: 1,
            values: Values::U8(&self.types),
        };
        data_array(w, &types)?;
        if let Some((faces, faceoffsets)) = &self.faces {
            data_array(w, &Array::i64("faces", 1, faces))?;
            data_array(w, &Array::i64("faceoffsets", 1, faceoffsets))?;
        }
        writeln!(w, "      </Cells>")?;
        for (tag, arrays) in [
            ("PointData", &self.point_data),
            ("CellData", &self.cell_data),
        ] {
            if arrays.is_empty() {
                continue;
            }
            writeln!(w, "      <{tag}>")?;
            for a in arrays.iter() {
                data_array(w, a)?;
            }
            writeln!(w, "      </{tag}>")?;
        }
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </UnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    }
}

/// One inline binary `DataArray`: a UInt64 byte count, then the data,
/// base64 as one block.
fn data_array(w: &mut dyn Write, a: &Array) -> io::Result<()> {
    let data = a.values.le_bytes();
    debug_assert_eq!(a.values.len() % a.components.max(1), 0, "{}", a.name);
    let mut block = Vec::with_capacity(8 + data.len());
    block.extend_from_slice(&(data.len() as u64).to_le_bytes());
    block.extend_from_slice(&data);
    // NumberOfComponents only for vectors: meshio reshapes 1-component cell
    // arrays to columns and then fails to read polyhedra.
    let comps = if a.components > 1 {
        format!(" NumberOfComponents=\"{}\"", a.components)
    } else {
        String::new()
    };
    writeln!(
        w,
        "        <DataArray type=\"{}\" Name=\"{}\"{comps} format=\"binary\">",
        a.values.vtk_type(),
        a.name
    )?;
    w.write_all(
        base64::engine::general_purpose::STANDARD
            .encode(&block)
            .as_bytes(),
    )?;
    writeln!(w)?;
    writeln!(w, "        </DataArray>")
}

/// A `.pvd` collection: each frame's time and its files, one `part` per
/// file of a frame (ParaView shows each part as its own block).
pub fn write_pvd(w: &mut dyn Write, frames: &[(f64, Vec<String>)]) -> io::Result<()> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (t, files) in frames {
        for (part, f) in files.iter().enumerate() {
            let _ = writeln!(
                s,
                "<DataSet timestep=\"{t:e}\" part=\"{part}\" file=\"{f}\"/>"
            );
        }
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    w.write_all(s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(g: &Grid) -> String {
        let mut out = Vec::new();
        g.write(&mut out).unwrap();
        String::from_utf8(out).unwrap()
    }

    /// The decoded bytes of the array named `name`.
    fn decoded(text: &str, name: &str) -> Vec<u8> {
        let at = text.find(&format!("Name=\"{name}\"")).unwrap();
        let body = text[at..].lines().nth(1).unwrap().trim();
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(body)
            .unwrap();
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        assert_eq!(n, bytes.len() - 8, "{name}: the header counts the bytes");
        bytes[8..].to_vec()
    }

    #[test]
    fn lines_carry_their_ids_offsets_and_data_exactly() {
        let points = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 2.0, 0.0];
        let mut g = Grid::cells(&points, [[0, 1], [1, 2]], LINE);
        let damage = [0.25, f64::NAN];
        g.cell_data.push(Array::f64("damage", 1, &damage));
        let t = text(&g);
        assert!(t.contains("NumberOfPoints=\"3\" NumberOfCells=\"2\""));
        let ids: Vec<i64> = (decoded(&t, "connectivity").chunks(8))
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(ids, [0, 1, 1, 2]);
        assert_eq!(decoded(&t, "types"), [LINE, LINE]);
        let d: Vec<f64> = (decoded(&t, "damage").chunks(8))
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(d[0], 0.25);
        assert!(d[1].is_nan(), "values are written as they are");
        assert!(!t.contains("PointData"), "no empty sections");
    }

    #[test]
    fn vectors_say_their_components_scalars_do_not() {
        let points = [0.0; 3];
        let mut g = Grid::vertices(&points);
        g.point_data.push(Array::f64("u", 3, &[1.0, 2.0, 3.0]));
        g.point_data.push(Array::i32("set", 1, &[2]));
        let t = text(&g);
        assert!(t.contains("Name=\"u\" NumberOfComponents=\"3\""));
        assert!(t.contains("type=\"Int32\" Name=\"set\" format"));
    }

    #[test]
    fn a_collection_lists_every_part_of_every_frame() {
        let mut out = Vec::new();
        let frames = [
            (0.0, vec!["a_0.vtu".to_string(), "b_0.vtu".to_string()]),
            (1.5e-3, vec!["a_1.vtu".to_string(), "b_1.vtu".to_string()]),
        ];
        write_pvd(&mut out, &frames).unwrap();
        let t = String::from_utf8(out).unwrap();
        assert!(t.contains("timestep=\"1.5e-3\" part=\"1\" file=\"b_1.vtu\""));
        assert_eq!(t.matches("<DataSet").count(), 4);
    }
}
