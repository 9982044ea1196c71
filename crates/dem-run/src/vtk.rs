//! VTK time series of a run: per frame, `elements_NNNNNN.vtu` (one vertex per
//! element with displacement, rotation, mean damage, virial stress and its
//! sets) and
//! `bonds_NNNNNN.vtu` (one line per bond with its damage), listed with their
//! times in `series.pvd` for ParaView ([`dem_io::vtu`]). Every file is
//! written atomically.

use std::path::{Path, PathBuf};

use dem_geometry::ElementSets;
use dem_io::vtu::{Array, Grid, LINE};
use dem_io::write_atomic;
use dem_solver::Simulation;

/// The frames written so far, rewritten into `series.pvd` after each frame.
pub struct VtkSeries {
    dir: PathBuf,
    frames: Vec<(f64, String, String)>,
    /// The element set arrays of every frame ([`ElementSets::vtk_arrays`]).
    sets: Vec<(String, Vec<i32>)>,
}

impl VtkSeries {
    /// A series in `dir` of a specimen of `n` elements with these sets.
    pub fn new(dir: &Path, sets: &ElementSets, n: usize) -> Self {
        Self::resume(dir, Vec::new(), sets, n)
    }

    /// A series whose first frames were written before a checkpoint.
    pub fn resume(
        dir: &Path,
        frames: Vec<(f64, String, String)>,
        sets: &ElementSets,
        n: usize,
    ) -> Self {
        VtkSeries {
            dir: dir.to_path_buf(),
            frames,
            sets: sets.vtk_arrays(n),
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
        let points: Vec<f64> = f.position.iter().flat_map(|p| p.to_array()).collect();
        let disp: Vec<f64> = f.displacement.iter().flat_map(|v| v.to_array()).collect();
        let rot: Vec<f64> = f.rotation.iter().flat_map(|v| v.to_array()).collect();
        let stress: Vec<f64> = (f.stress.iter())
            .flat_map(|m| m.transpose().to_cols_array())
            .collect();
        let stress_yy: Vec<f64> = f.stress.iter().map(|m| m.y_axis.y).collect();
        let mut elements = Grid::vertices(&points);
        elements.point_data = vec![
            Array::f64("displacement", 3, &disp),
            Array::f64("rotation", 3, &rot),
            Array::f64("damage", 1, &f.damage),
            Array::f64("stress", 9, &stress),
            Array::f64("stress_yy", 1, &stress_yy),
        ];
        (elements.point_data).extend(self.sets.iter().map(|(name, v)| Array::i32(name, 1, v)));
        write_atomic(&self.dir.join(&el_name), |w| elements.write(w))?;
        let bonds = &sim.scene.bonds;
        let ends = (bonds.constant.iter()).map(|b| [i64::from(b.i), i64::from(b.j)]);
        let mut lines = Grid::cells(&points, ends, LINE);
        let damage: Vec<f64> = bonds.history.iter().map(|s| s.damage).collect();
        lines.cell_data = vec![Array::f64("damage", 1, &damage)];
        write_atomic(&self.dir.join(&bond_name), |w| lines.write(w))?;
        self.frames.push((t, el_name, bond_name));
        self.write_pvd()
    }

    fn write_pvd(&self) -> std::io::Result<()> {
        let frames: Vec<(f64, Vec<String>)> = (self.frames.iter())
            .map(|(t, e, b)| (*t, vec![e.clone(), b.clone()]))
            .collect();
        write_atomic(&self.dir.join("series.pvd"), |w| {
            dem_io::vtu::write_pvd(w, &frames)
        })
    }
}
