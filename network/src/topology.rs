//! Topologies: cells on hexagonal patches, which port of which cell faces what, interfaces, and
//! the faults to inject. Built from [`NetworkConfig`] with errors that name the offending field.

use std::collections::{HashMap, VecDeque};

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::config::{FaultConfig, NetworkConfig, PatchShape, PortRef};
use crate::lattice::{self, Axial};

/// A configuration error: `path` names the field (e.g. `patches[1].rows`), `msg` says what is wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{path}: {msg}")]
pub struct ConfigError {
    pub path: String,
    pub msg: String,
}

fn err(path: impl Into<String>, msg: impl Into<String>) -> ConfigError {
    ConfigError {
        path: path.into(),
        msg: msg.into(),
    }
}

/// What is behind a port.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Peer {
    None,
    Cell { cell: u32, port: u8 },
    Interface(u16),
}

/// Where a cell sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Site {
    pub patch: u16,
    pub axial: Axial,
}

/// A cell port.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, PartialOrd, Ord)]
pub struct PortAt {
    pub cell: u32,
    pub port: u8,
}

/// A fault resolved to cells and ports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fault {
    pub at_ns: u64,
    /// Links to cut, each given by one of its two ends.
    pub cut_links: Vec<PortAt>,
    pub kill_cells: Vec<u32>,
    /// The killed cells are switched on again this long after the fault.
    pub power_on_after_ns: Option<u64>,
}

/// A complete skin network layout.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Topology {
    pub patch_names: Vec<String>,
    pub sites: Vec<Site>,
    pub peers: Vec<[Peer; 4]>,
    /// Interface k sits on this cell port.
    pub interfaces: Vec<PortAt>,
    pub faults: Vec<Fault>,
}

/// The most cells a configured skin may have: generous (a 30,000-cell skin fits three times
/// over), and checked before anything is allocated.
pub const MAX_CELLS: u64 = 100_000;

/// The skin's size from the patches' fields alone; more than [`MAX_CELLS`] is refused.
fn check_size(cfg: &NetworkConfig) -> Result<(), ConfigError> {
    let field = |v: Option<i64>| v.unwrap_or(0).max(0) as u64;
    let mut total: u64 = 0;
    for (pi, p) in cfg.patches.iter().enumerate() {
        let n = match p.shape {
            PatchShape::Rect => field(p.rows).saturating_mul(field(p.cols)),
            PatchShape::Compact | PatchShape::Chain => field(p.cells),
        };
        total = total.saturating_add(n);
        if total > MAX_CELLS {
            return Err(err(
                format!("patches[{pi}]"),
                format!("the skin would have more than {MAX_CELLS} cells (at least {total})"),
            ));
        }
    }
    Ok(())
}

impl Topology {
    pub fn cell_count(&self) -> usize {
        self.sites.len()
    }

    /// Cell-to-cell links, each once (the end with the lower cell index first).
    pub fn links(&self) -> Vec<(PortAt, PortAt)> {
        let mut v = Vec::new();
        for (c, ps) in self.peers.iter().enumerate() {
            for (p, peer) in ps.iter().enumerate() {
                if let Peer::Cell { cell, port } = *peer
                    && (c as u32) < cell
                {
                    v.push((
                        PortAt {
                            cell: c as u32,
                            port: p as u8,
                        },
                        PortAt { cell, port },
                    ));
                }
            }
        }
        v
    }

    /// Breadth-first hop distance of every cell from the nearest interface (None: cut off),
    /// counting the cell at an interface as depth 1, over links accepted by `alive`.
    pub fn depths(
        &self,
        alive: impl Fn(PortAt) -> bool,
        cell_alive: impl Fn(u32) -> bool,
    ) -> Vec<Option<u32>> {
        let mut d = vec![None; self.sites.len()];
        let mut queue = VecDeque::new();
        for &i in &self.interfaces {
            if cell_alive(i.cell) && alive(i) && d[i.cell as usize].is_none() {
                d[i.cell as usize] = Some(1);
                queue.push_back(i.cell);
            }
        }
        while let Some(c) = queue.pop_front() {
            let dc = d[c as usize].unwrap_or(0);
            for (p, peer) in self.peers[c as usize].iter().enumerate() {
                if let Peer::Cell { cell, .. } = *peer
                    && d[cell as usize].is_none()
                    && cell_alive(cell)
                    && alive(PortAt {
                        cell: c,
                        port: p as u8,
                    })
                {
                    d[cell as usize] = Some(dc + 1);
                    queue.push_back(cell);
                }
            }
        }
        d
    }

    /// Build from explicit wiring (e.g. a skin mounted on a robot): each cell's site, the cell behind
    /// each of its ports, and the interface ports. The wiring must be symmetric and use free ports.
    pub fn from_wiring(
        patch_names: Vec<String>,
        sites: Vec<Site>,
        neighbors: &[[Option<usize>; 4]],
        interfaces: &[PortAt],
    ) -> Result<Topology, ConfigError> {
        if sites.len() != neighbors.len() {
            return Err(err("skin", "one neighbour list per cell is needed"));
        }
        let n = sites.len();
        let mut peers = vec![[Peer::None; 4]; n];
        for (c, ns) in neighbors.iter().enumerate() {
            for (p, nb) in ns.iter().enumerate() {
                if let Some(j) = *nb {
                    if j >= n || j == c {
                        return Err(err(
                            format!("skin.cells[{c}].port{p}"),
                            "wired to a cell that does not exist",
                        ));
                    }
                    // the far end is the port of j that points back at c
                    let back =
                        neighbors[j]
                            .iter()
                            .position(|&x| x == Some(c))
                            .ok_or_else(|| {
                                err(
                                    format!("skin.cells[{c}].port{p}"),
                                    format!("cell {j} is not wired back"),
                                )
                            })?;
                    peers[c][p] = Peer::Cell {
                        cell: j as u32,
                        port: back as u8,
                    };
                }
            }
        }
        let mut ifs = Vec::new();
        for (k, at) in interfaces.iter().enumerate() {
            if at.cell as usize >= n || at.port > 3 {
                return Err(err(
                    format!("interfaces[{k}]"),
                    "names a cell or port that does not exist",
                ));
            }
            if peers[at.cell as usize][at.port as usize] != Peer::None {
                return Err(err(
                    format!("interfaces[{k}]"),
                    "that port faces another cell; an interface needs a free boundary port",
                ));
            }
            peers[at.cell as usize][at.port as usize] = Peer::Interface(k as u16);
            ifs.push(*at);
        }
        if ifs.is_empty() {
            return Err(err("interfaces", "no interface"));
        }
        Ok(Topology {
            patch_names,
            sites,
            peers,
            interfaces: ifs,
            faults: Vec::new(),
        })
    }

    /// Build from a configuration; `seed` fixes cell serial numbers and seeded faults.
    pub fn from_config(cfg: &NetworkConfig, seed: u64) -> Result<Topology, ConfigError> {
        if cfg.patches.is_empty() {
            return Err(err("patches", "at least one patch is needed"));
        }
        check_size(cfg)?;
        let mut patch_names = Vec::new();
        let mut sites = Vec::new();
        // per patch: axial → cell index, and cell order
        let mut patch_cells: Vec<HashMap<Axial, u32>> = Vec::new();
        let mut patch_order: Vec<Vec<u32>> = Vec::new();
        for (pi, p) in cfg.patches.iter().enumerate() {
            let path = format!("patches[{pi}]");
            if p.name.trim().is_empty() {
                return Err(err(format!("{path}.name"), "must not be empty"));
            }
            if patch_names.contains(&p.name) {
                return Err(err(
                    format!("{path}.name"),
                    format!("patch `{}` is defined twice", p.name),
                ));
            }
            let positive = |v: Option<i64>, field: &str| -> Result<u32, ConfigError> {
                match v {
                    None => Err(err(format!("{path}.{field}"), "missing")),
                    Some(x) if x <= 0 => Err(err(
                        format!("{path}.{field}"),
                        format!("must be at least 1, got {x}"),
                    )),
                    Some(x) if x > 1_000_000 => {
                        Err(err(format!("{path}.{field}"), format!("too large: {x}")))
                    }
                    Some(x) => Ok(x as u32),
                }
            };
            let mut coords = match p.shape {
                PatchShape::Rect => {
                    lattice::rectangle(positive(p.rows, "rows")?, positive(p.cols, "cols")?)
                }
                PatchShape::Compact => lattice::compact(positive(p.cells, "cells")?),
                PatchShape::Chain => lattice::chain(positive(p.cells, "cells")?),
            };
            for (hi, h) in p.holes.iter().enumerate() {
                let a = match p.shape {
                    PatchShape::Rect => lattice::offset_to_axial(h[0], h[1]),
                    _ => (h[0], h[1]),
                };
                let before = coords.len();
                coords.retain(|&c| c != a);
                if coords.len() == before {
                    return Err(err(
                        format!("{path}.holes[{hi}]"),
                        format!("{h:?} is not a cell of patch `{}`", p.name),
                    ));
                }
            }
            if coords.is_empty() {
                return Err(err(format!("{path}.holes"), "the holes remove every cell"));
            }
            let mut map = HashMap::new();
            let mut order = Vec::new();
            for a in coords {
                let idx = sites.len() as u32;
                sites.push(Site {
                    patch: pi as u16,
                    axial: a,
                });
                map.insert(a, idx);
                order.push(idx);
            }
            patch_names.push(p.name.clone());
            patch_cells.push(map);
            patch_order.push(order);
        }
        let mut peers = vec![[Peer::None; 4]; sites.len()];
        for (i, s) in sites.iter().enumerate() {
            for p in 0..4u8 {
                let n = lattice::port_neighbor(s.axial, p);
                if let Some(&j) = patch_cells[s.patch as usize].get(&n) {
                    peers[i][p as usize] = Peer::Cell {
                        cell: j,
                        port: cells::opposite_port(p),
                    };
                }
            }
        }
        let resolve = |r: &PortRef, path: &str, need_port: bool| -> Result<PortAt, ConfigError> {
            let pi = patch_names
                .iter()
                .position(|n| *n == r.patch)
                .ok_or_else(|| {
                    err(
                        format!("{path}.patch"),
                        format!("no patch named `{}`", r.patch),
                    )
                })?;
            let cell = match (r.row, r.col, r.index) {
                (Some(row), Some(col), None) => {
                    let a = match cfg.patches[pi].shape {
                        PatchShape::Rect => lattice::offset_to_axial(row, col),
                        _ => (col, row),
                    };
                    *patch_cells[pi].get(&a).ok_or_else(|| {
                        err(
                            format!("{path}.row"),
                            format!("no cell at row {row}, col {col} in patch `{}`", r.patch),
                        )
                    })?
                }
                (None, None, Some(ix)) => *patch_order[pi].get(ix as usize).ok_or_else(|| {
                    err(
                        format!("{path}.index"),
                        format!("patch `{}` has {} cells", r.patch, patch_order[pi].len()),
                    )
                })?,
                _ => {
                    return Err(err(
                        path.to_string(),
                        "give either `row` and `col`, or `index`",
                    ));
                }
            };
            let port = match r.port {
                Some(p) if (0..4).contains(&p) => p as u8,
                Some(p) => {
                    return Err(err(format!("{path}.port"), format!("must be 0–3, got {p}")));
                }
                None if need_port => return Err(err(format!("{path}.port"), "missing")),
                None => 0,
            };
            Ok(PortAt { cell, port })
        };
        for (ji, j) in cfg.joins.iter().enumerate() {
            let a = resolve(&j.a, &format!("joins[{ji}].a"), true)?;
            let b = resolve(&j.b, &format!("joins[{ji}].b"), true)?;
            for (end, x) in [("a", a), ("b", b)] {
                if peers[x.cell as usize][x.port as usize] != Peer::None {
                    return Err(err(
                        format!("joins[{ji}].{end}.port"),
                        "that port is already wired (not a free boundary port)",
                    ));
                }
                let _ = end;
            }
            if a.cell == b.cell {
                return Err(err(
                    format!("joins[{ji}]"),
                    "a cable must join two different cells",
                ));
            }
            peers[a.cell as usize][a.port as usize] = Peer::Cell {
                cell: b.cell,
                port: b.port,
            };
            peers[b.cell as usize][b.port as usize] = Peer::Cell {
                cell: a.cell,
                port: a.port,
            };
        }
        let mut interfaces = Vec::new();
        for (ii, r) in cfg.interfaces.ports.iter().enumerate() {
            let path = format!("interfaces.ports[{ii}]");
            let at = resolve(r, &path, true)?;
            if peers[at.cell as usize][at.port as usize] != Peer::None {
                return Err(err(
                    format!("{path}.port"),
                    format!(
                        "port {} of that cell in patch `{}` faces another cell; an interface needs a free boundary port",
                        at.port, r.patch
                    ),
                ));
            }
            peers[at.cell as usize][at.port as usize] = Peer::Interface(interfaces.len() as u16);
            interfaces.push(at);
        }
        let auto = match cfg.interfaces.auto {
            None => 0,
            Some(k) if k < 0 => {
                return Err(err(
                    "interfaces.auto",
                    format!("must not be negative, got {k}"),
                ));
            }
            Some(k) => k as usize,
        };
        if auto > 0 {
            place_auto(&mut peers, &mut interfaces, auto).map_err(|m| err("interfaces.auto", m))?;
        }
        if interfaces.is_empty() {
            return Err(err(
                "interfaces",
                "no interface: list `ports` or set `auto` to at least 1",
            ));
        }
        let mut topo = Topology {
            patch_names: patch_names.clone(),
            sites,
            peers,
            interfaces,
            faults: Vec::new(),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xFA17);
        let mut faults = Vec::new();
        for (fi, f) in cfg.faults.iter().enumerate() {
            faults.push(resolve_fault(&topo, f, fi, &resolve, &mut rng)?);
        }
        topo.faults = faults;
        Ok(topo)
    }
}

fn resolve_fault(
    topo: &Topology,
    f: &FaultConfig,
    fi: usize,
    resolve: &dyn Fn(&PortRef, &str, bool) -> Result<PortAt, ConfigError>,
    rng: &mut ChaCha8Rng,
) -> Result<Fault, ConfigError> {
    let path = format!("faults[{fi}]");
    if !(f.at_s.is_finite() && f.at_s >= 0.0) {
        return Err(err(
            format!("{path}.at_s"),
            format!("must be a time ≥ 0, got {}", f.at_s),
        ));
    }
    let mut cut = Vec::new();
    for (i, r) in f.cut_links.iter().enumerate() {
        let at = resolve(r, &format!("{path}.cut_links[{i}]"), true)?;
        if !matches!(
            topo.peers[at.cell as usize][at.port as usize],
            Peer::Cell { .. } | Peer::Interface(_)
        ) {
            return Err(err(
                format!("{path}.cut_links[{i}].port"),
                "no link on that port",
            ));
        }
        cut.push(at);
    }
    let mut kill = Vec::new();
    for (i, r) in f.kill_cells.iter().enumerate() {
        kill.push(resolve(r, &format!("{path}.kill_cells[{i}]"), false)?.cell);
    }
    if let Some(frac) = f.fail_links {
        if !(0.0..=1.0).contains(&frac) {
            return Err(err(
                format!("{path}.fail_links"),
                format!("a fraction in [0, 1], got {frac}"),
            ));
        }
        let mut links = topo.links();
        links.shuffle(rng);
        let n = (frac * links.len() as f64).round() as usize;
        cut.extend(links.into_iter().take(n).map(|(a, _)| a));
    }
    if let Some(frac) = f.kill_fraction {
        if !(0.0..=1.0).contains(&frac) {
            return Err(err(
                format!("{path}.kill_fraction"),
                format!("a fraction in [0, 1], got {frac}"),
            ));
        }
        let n = (frac * topo.cell_count() as f64).round() as usize;
        let mut all: Vec<u32> = (0..topo.cell_count() as u32).collect();
        all.shuffle(rng);
        kill.extend(all.into_iter().take(n));
    }
    let _ = rng.random::<u8>();
    let power_on_after_ns = match f.power_on_after_s {
        Some(d) if !(d.is_finite() && d > 0.0 && d <= 3600.0) => {
            return Err(err(
                format!("{path}.power_on_after_s"),
                format!("seconds in (0, 3600], got {d}"),
            ));
        }
        Some(_) if kill.is_empty() => {
            return Err(err(
                format!("{path}.power_on_after_s"),
                "switches cells on again, but the fault kills none (kill_cells, kill_fraction)",
            ));
        }
        Some(d) => Some((d * 1e9).round() as u64),
        None => None,
    };
    Ok(Fault {
        at_ns: (f.at_s * 1e9).round() as u64,
        cut_links: cut,
        kill_cells: kill,
        power_on_after_ns,
    })
}

/// Place `k` interfaces on free boundary ports, each at the cell farthest (in hops) from the
/// interfaces already placed, so that trees stay shallow.
fn place_auto(
    peers: &mut [[Peer; 4]],
    interfaces: &mut Vec<PortAt>,
    k: usize,
) -> Result<(), String> {
    let n = peers.len();
    let free: Vec<PortAt> = (0..n as u32)
        .flat_map(|c| (0..4u8).map(move |p| PortAt { cell: c, port: p }))
        .filter(|pa| peers[pa.cell as usize][pa.port as usize] == Peer::None)
        .collect();
    if free.is_empty() {
        return Err("no free boundary port for an interface".into());
    }
    let mut dist = vec![u32::MAX; n];
    let bfs = |dist: &mut Vec<u32>, start: u32, peers: &[[Peer; 4]]| {
        let mut q = VecDeque::new();
        dist[start as usize] = 0;
        q.push_back(start);
        while let Some(c) = q.pop_front() {
            let d = dist[c as usize];
            for peer in &peers[c as usize] {
                if let Peer::Cell { cell, .. } = *peer
                    && dist[cell as usize] > d + 1
                {
                    dist[cell as usize] = d + 1;
                    q.push_back(cell);
                }
            }
        }
    };
    for i in interfaces.iter() {
        bfs(&mut dist, i.cell, peers);
    }
    for _ in 0..k {
        let best = free
            .iter()
            .filter(|pa| peers[pa.cell as usize][pa.port as usize] == Peer::None)
            .max_by_key(|pa| {
                (
                    dist[pa.cell as usize],
                    std::cmp::Reverse(pa.cell),
                    std::cmp::Reverse(pa.port),
                )
            })
            .copied()
            .ok_or_else(|| {
                format!(
                    "only {} free boundary ports for {} interfaces",
                    interfaces.len(),
                    k
                )
            })?;
        peers[best.cell as usize][best.port as usize] = Peer::Interface(interfaces.len() as u16);
        interfaces.push(best);
        bfs(&mut dist, best.cell, peers);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::*;

    fn rect(rows: i64, cols: i64) -> NetworkConfig {
        NetworkConfig {
            patches: vec![PatchConfig::rect("p", rows, cols)],
            joins: vec![],
            interfaces: InterfacesConfig {
                ports: vec![],
                auto: Some(1),
            },
            link: LinkConfig::default(),
            stream: StreamConfig::default(),
            faults: vec![],
            load: LoadConfig::default(),
        }
    }

    #[test]
    fn ports_pair_across_shared_edges() {
        let t = Topology::from_config(&rect(4, 5), 1).unwrap();
        for (c, ps) in t.peers.iter().enumerate() {
            for (p, peer) in ps.iter().enumerate() {
                if let Peer::Cell { cell, port } = *peer {
                    assert_eq!(
                        t.peers[cell as usize][port as usize],
                        Peer::Cell {
                            cell: c as u32,
                            port: p as u8
                        }
                    );
                    assert_eq!(port, cells::opposite_port(p as u8));
                    assert_eq!(
                        lattice::distance(t.sites[c].axial, t.sites[cell as usize].axial),
                        1
                    );
                }
            }
        }
    }

    #[test]
    fn zero_rows_is_an_error_naming_the_field() {
        let e = Topology::from_config(&rect(0, 5), 1).unwrap_err();
        assert_eq!(e.path, "patches[0].rows");
    }

    #[test]
    fn interface_on_interior_port_is_refused() {
        let mut cfg = rect(3, 3);
        cfg.interfaces = InterfacesConfig {
            ports: vec![PortRef {
                patch: "p".into(),
                row: Some(1),
                col: Some(1),
                index: None,
                port: Some(0),
            }],
            auto: None,
        };
        let e = Topology::from_config(&cfg, 1).unwrap_err();
        assert_eq!(e.path, "interfaces.ports[0].port");
    }

    #[test]
    fn no_interface_is_refused() {
        let mut cfg = rect(2, 2);
        cfg.interfaces = InterfacesConfig::default();
        assert_eq!(
            Topology::from_config(&cfg, 1).unwrap_err().path,
            "interfaces"
        );
    }

    #[test]
    fn auto_interfaces_spread_out() {
        let mut cfg = rect(10, 10);
        cfg.interfaces.auto = Some(4);
        let t = Topology::from_config(&cfg, 1).unwrap();
        let d = t.depths(|_| true, |_| true);
        let max = d.iter().map(|x| x.unwrap()).max().unwrap();
        assert!(max <= 8, "max depth {max} with 4 interfaces on 10x10");
    }
}
