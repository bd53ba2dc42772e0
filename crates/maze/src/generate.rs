//! The labmaze `RandomMaze` algorithm (ENV_SPEC §2.4), step by step, on three
//! H×W grids. Every random draw happens in the same order as in labmaze 1.0.6,
//! which is what makes the output byte-identical.

use std::collections::BTreeMap;

use crate::rng::Mt19937_64;
use crate::{Maze, MazeParams};

const WALL: u8 = b'*';
const FLOOR: u8 = b' ';
/// Temporary door marker (ENV_SPEC §2.4 step 3): neither wall nor floor.
const DOOR: u8 = 0x01;

/// The fixed direction order of ENV_SPEC §2.2: down, up, right, left, as (d_row, d_col).
const DIRS: [(isize, isize); 4] = [(1, 0), (-1, 0), (0, 1), (0, -1)];

/// A room: full-resolution rectangle, top-left (r, c), size rows × cols.
#[derive(Clone, Copy)]
struct Room {
    r: usize,
    c: usize,
    rows: usize,
    cols: usize,
}

impl Room {
    fn overlaps(&self, o: &Room) -> bool {
        self.r < o.r + o.rows
            && o.r < self.r + self.rows
            && self.c < o.c + o.cols
            && o.c < self.c + self.cols
    }
}

/// Entity and id layers (variations are derived from ids at the end) with labmaze's out-of-bounds rules (ENV_SPEC §2.2).
struct Grid {
    h: usize,
    w: usize,
    entity: Vec<u8>,
    ids: Vec<u32>,
}

impl Grid {
    #[inline]
    fn index(&self, r: isize, c: isize) -> Option<usize> {
        (r >= 0 && c >= 0 && (r as usize) < self.h && (c as usize) < self.w)
            .then(|| r as usize * self.w + c as usize)
    }
    /// Out-of-bounds reads give `'\0'`.
    #[inline]
    fn get(&self, r: isize, c: isize) -> u8 {
        self.index(r, c).map_or(0, |i| self.entity[i])
    }
    /// Out-of-bounds writes are ignored.
    #[inline]
    fn set(&mut self, r: isize, c: isize, v: u8) {
        if let Some(i) = self.index(r, c) {
            self.entity[i] = v;
        }
    }
    /// Out-of-bounds ids read 0.
    #[inline]
    fn id(&self, r: isize, c: isize) -> u32 {
        self.index(r, c).map_or(0, |i| self.ids[i])
    }
    #[inline]
    fn carve(&mut self, r: isize, c: isize, id: u32) {
        if let Some(i) = self.index(r, c) {
            self.entity[i] = FLOOR;
            self.ids[i] = id;
        }
    }
}

/// Runs ENV_SPEC §2.4 steps 1–8 on already validated parameters.
pub(crate) fn run(p: &MazeParams) -> Maze {
    let (h, w) = (p.height, p.width);
    let mut rng = Mt19937_64::new(p.random_seed); // §2.3 engine
    let mut g = Grid {
        h,
        w,
        entity: vec![WALL; h * w],
        ids: vec![0; h * w],
    };

    let rooms = place_rooms(p, &mut rng);
    for (k, room) in rooms.iter().enumerate() {
        for r in room.r..room.r + room.rows {
            for c in room.c..room.c + room.cols {
                g.carve(r as isize, c as isize, k as u32 + 1); // §2.4.1: room k gets id k+1
            }
        }
    }
    carve_corridors(&mut g, rooms.len() as u32 + 1, &mut rng);
    let doors = connect_regions(&mut g, p.extra_connection_probability, &mut rng);

    // §2.4.4 variations: room id k+1 → 'A' + k mod max_variations; the rest '.'.
    let mut variations = vec![b'.'; h * w];
    for (v, &id) in variations.iter_mut().zip(&g.ids) {
        if id >= 1 && id as usize <= rooms.len() {
            *v = b'A' + ((id as usize - 1) % p.max_variations) as u8;
        }
    }

    if p.simplify {
        remove_dead_ends(&mut g);
        remove_horseshoes(&mut g);
    }
    place_tokens(&mut g, &rooms, p.spawns_per_room, p.spawn_token, &mut rng);
    place_tokens(&mut g, &rooms, p.objects_per_room, p.object_token, &mut rng);

    // §2.4.7 doors: a doorway opens only if the larger-id side is still open.
    for &(r, c, (dr, dc)) in &doors {
        let v = if g.get(r + dr, c + dc) == WALL {
            WALL
        } else if p.has_doors {
            if dc == 0 {
                b'H'
            } else {
                b'I'
            }
        } else {
            FLOOR
        };
        g.set(r, c, v);
    }

    Maze {
        height: h,
        width: w,
        entity: g.entity,
        variations,
    }
}

/// §2.4.1: sample non-overlapping rooms on the odd lattice, then shuffle them.
fn place_rooms(p: &MazeParams, rng: &mut Mt19937_64) -> Vec<Room> {
    let (hh, ww) = (((p.height - 1) / 2) as i64, ((p.width - 1) / 2) as i64);
    // C++ integer division truncates toward zero, so sizes 1 and 2 both give 0.
    let lo = ((p.room_min_size as i64) - 1) / 2;
    let hi = ((p.room_max_size as i64) - 1) / 2;
    let mid = (lo + hi) / 2;
    let target = p.height * p.width;
    let mut rooms: Vec<Room> = Vec::new();
    let (mut retries, mut placed) = (0usize, 0usize);
    while retries < p.retry_count
        && placed < target
        && (p.max_rooms == 0 || rooms.len() != p.max_rooms)
    {
        let mut rw = rng.guarded(lo, mid);
        let mut rh = rng.guarded(lo, mid);
        if rng.guarded(0, 1) == 0 {
            rw += rng.guarded(mid, hi) - mid;
        } else {
            rh += rng.guarded(mid, hi) - mid;
        }
        let r0 = rng.guarded(0, hh - rh - 1);
        let c0 = rng.guarded(0, ww - rw - 1);
        let room = Room {
            r: (2 * r0 + 1) as usize,
            c: (2 * c0 + 1) as usize,
            rows: (2 * rh + 1) as usize,
            cols: (2 * rw + 1) as usize,
        };
        if rooms.iter().any(|o| o.overlaps(&room)) {
            retries += 1;
        } else {
            placed += room.rows * room.cols;
            rooms.push(room);
        }
    }
    rng.shuffle(&mut rooms);
    rooms
}

/// §2.4.2: randomised depth-first corridors from every still-empty odd cell.
fn carve_corridors(g: &mut Grid, mut next_id: u32, rng: &mut Mt19937_64) {
    let mut stack: Vec<(isize, isize)> = Vec::new();
    let mut options: Vec<(isize, isize)> = Vec::with_capacity(4);
    for r in (1..g.h as isize).step_by(2) {
        for c in (1..g.w as isize).step_by(2) {
            if g.id(r, c) != 0 {
                continue;
            }
            g.carve(r, c, next_id);
            stack.push((r, c));
            while let Some(&(tr, tc)) = stack.last() {
                options.clear();
                for &(dr, dc) in &DIRS {
                    if g.index(tr + 2 * dr, tc + 2 * dc).is_some()
                        && g.id(tr + 2 * dr, tc + 2 * dc) == 0
                    {
                        options.push((dr, dc));
                    }
                }
                if options.is_empty() {
                    stack.pop();
                    continue;
                }
                let (dr, dc) = options[rng.uniform(0, options.len() as i64 - 1) as usize];
                g.carve(tr + dr, tc + dc, next_id);
                g.carve(tr + 2 * dr, tc + 2 * dc, next_id);
                stack.push((tr + 2 * dr, tc + 2 * dc));
            }
            next_id += 1;
        }
    }
}

/// A doorway cell and the direction towards the region with the larger id.
type Door = (isize, isize, (isize, isize));

/// §2.4.3: one random door per pair of touching regions (ordered by id pair),
/// then extra doors with probability `extra_p`. Returns doors in insertion order.
fn connect_regions(g: &mut Grid, extra_p: f64, rng: &mut Mt19937_64) -> Vec<Door> {
    let mut candidates: BTreeMap<(u32, u32), Vec<Door>> = BTreeMap::new();
    for r in (1..g.h as isize).step_by(2) {
        for c in (1..g.w as isize).step_by(2) {
            let id0 = g.id(r, c);
            if id0 == 0 {
                continue;
            }
            for &(dr, dc) in &DIRS {
                if g.index(r + 2 * dr, c + 2 * dc).is_none() {
                    continue;
                }
                let id1 = g.id(r + 2 * dr, c + 2 * dc);
                if id1 != 0 && id1 > id0 {
                    candidates
                        .entry((id0, id1))
                        .or_default()
                        .push((r + dr, c + dc, (dr, dc)));
                }
            }
        }
    }
    let mut doors = Vec::new();
    for list in candidates.values() {
        let door = list[rng.uniform(0, list.len() as i64 - 1) as usize];
        g.set(door.0, door.1, DOOR);
        doors.push(door);
    }
    for list in candidates.values() {
        for &door in list {
            let (r, c, _) = door;
            // R() is drawn for every candidate, even when extra_p = 0.
            if rng.real() <= extra_p && DIRS.iter().all(|&(dr, dc)| g.get(r + dr, c + dc) != DOOR) {
                g.set(r, c, DOOR);
                doors.push(door);
            }
        }
    }
    doors
}

/// §2.4.5 dead-end removal: erase corridor ends cell by cell.
fn remove_dead_ends(g: &mut Grid) {
    // Neighbour order of this step: up, down, left, right.
    const NEIGHBOURS: [(isize, isize); 4] = [(-1, 0), (1, 0), (0, -1), (0, 1)];
    for start in 0..g.h * g.w {
        let (mut r, mut c) = ((start / g.w) as isize, (start % g.w) as isize);
        loop {
            if g.get(r, c) != FLOOR {
                break;
            }
            let (mut floors, mut walls, mut total) = (0, 0, 0);
            let mut last_floor = (r, c);
            for &(dr, dc) in &NEIGHBOURS {
                if g.index(r + dr, c + dc).is_none() {
                    continue;
                }
                total += 1;
                match g.get(r + dr, c + dc) {
                    FLOOR => {
                        floors += 1;
                        last_floor = (r + dr, c + dc);
                    }
                    WALL => walls += 1,
                    _ => {}
                }
            }
            if walls + 1 < total {
                break;
            }
            g.set(r, c, WALL);
            if floors == 0 {
                break;
            }
            (r, c) = last_floor;
        }
    }
}

/// §2.4.5 horseshoe removal: repeatedly straighten U-shaped detours of width `n`.
fn remove_horseshoes(g: &mut Grid) {
    let mut n = 1usize;
    while n + 3 < g.w {
        let mut removed = false;
        for i in 0..g.h * g.w {
            if bend(g, (i / g.w) as isize, (i % g.w) as isize, n as isize) {
                removed = true;
                break;
            }
        }
        if removed && n != 1 {
            n = 1;
        } else {
            n += 1;
        }
    }
}

/// `bend(p, n)` of §2.4.5; returns whether anything was removed.
fn bend(g: &mut Grid, mut pr: isize, mut pc: isize, n: isize) -> bool {
    let mut removed = false;
    'outer: loop {
        if g.get(pr, pc) != WALL {
            break;
        }
        for &(vr, vc) in &DIRS {
            let (ur, uc) = (vc, -vr);
            // Every cell of the pattern must be wall or floor and out-of-bounds is
            // neither, so a pattern whose bounding box (a ∈ [−2, n+1], b ∈ [−1, 2])
            // leaves the grid cannot match; inside it, P(a, b) is a plain index.
            let corner = |a: isize, b: isize| g.index(pr + a * ur + b * vr, pc + a * uc + b * vc);
            if corner(-2, -1).is_none() || corner(n + 1, 2).is_none() {
                continue;
            }
            let w = g.w as isize;
            let (p0, du, dv) = (pr * w + pc, ur * w + uc, vr * w + vc);
            let at = |a: isize, b: isize| (p0 + a * du + b * dv) as usize; // P(a, b) = p + a·u + b·v
            let e = &g.entity;
            // The conjunction of §2.4 step 5; the rarely true floor tests come first so most
            // cells fail after one or two reads (the order does not change the result).
            let matches = e[at(-1, 0)] == FLOOR
                && e[at(n, 0)] == FLOOR
                && e[at(0, 1)] == FLOOR
                && (0..n).all(|a| e[at(a, 0)] == WALL && e[at(a, -1)] == WALL)
                && (-1..=n).all(|a| e[at(a, 1)] == FLOOR && e[at(a, 2)] == WALL)
                && e[at(-2, 1)] == WALL
                && e[at(n + 1, 1)] == WALL;
            if matches {
                for a in 0..n {
                    g.entity[at(a, 0)] = g.entity[at(a, 1)];
                }
                for a in -1..=n {
                    g.entity[at(a, 1)] = WALL;
                }
                pr -= vr;
                pc -= vc;
                removed = true;
                continue 'outer;
            }
        }
        break;
    }
    removed
}

/// §2.4.6: in each room (shuffled order), shuffle its floor cells and put `token`
/// on the first `min(count, per_room)`.
fn place_tokens(g: &mut Grid, rooms: &[Room], per_room: usize, token: u8, rng: &mut Mt19937_64) {
    let mut cells: Vec<usize> = Vec::new();
    for room in rooms {
        cells.clear();
        for r in room.r..room.r + room.rows {
            for c in room.c..room.c + room.cols {
                let i = r * g.w + c;
                if g.entity[i] == FLOOR {
                    cells.push(i);
                }
            }
        }
        rng.shuffle(&mut cells);
        for &i in cells.iter().take(per_room) {
            g.entity[i] = token;
        }
    }
}
