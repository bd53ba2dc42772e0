//! Structural properties every labmaze maze has (ENV_SPEC §2.5), checked over many seeds
//! beyond the golden set.

use maze::{generate, Maze, MazeParams};

fn dmlab(size: usize, max_rooms: usize, room_max_size: usize, seed: u64) -> MazeParams {
    MazeParams {
        height: size,
        width: size,
        max_rooms,
        room_min_size: 3,
        room_max_size,
        max_variations: 26,
        spawns_per_room: 5,
        objects_per_room: 4,
        object_token: b'A',
        random_seed: seed,
        ..MazeParams::default()
    }
}

fn open(m: &Maze, r: usize, c: usize) -> bool {
    let v = m.at(r, c);
    v != b'*' && v != 0
}

fn neighbours(m: &Maze, r: usize, c: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
    [(1isize, 0isize), (-1, 0), (0, 1), (0, -1)]
        .into_iter()
        .filter_map(move |(dr, dc)| {
            let (nr, nc) = (r as isize + dr, c as isize + dc);
            (nr >= 0 && nc >= 0 && open(m, nr as usize, nc as usize))
                .then_some((nr as usize, nc as usize))
        })
}

fn check(m: &Maze, p: &MazeParams) {
    let (h, w) = (m.height, m.width);
    assert_eq!(m.entity.len(), h * w);
    for r in 0..h {
        for c in 0..w {
            if r == 0 || c == 0 || r == h - 1 || c == w - 1 {
                assert_eq!(m.at(r, c), b'*', "border ({r},{c}) open, {p:?}");
            }
        }
    }
    // All open cells form one 4-connected component.
    let cells: Vec<(usize, usize)> = (0..h * w)
        .map(|i| (i / w, i % w))
        .filter(|&(r, c)| open(m, r, c))
        .collect();
    assert!(!cells.is_empty(), "{p:?}");
    let mut seen = vec![false; h * w];
    let mut stack = vec![cells[0]];
    seen[cells[0].0 * w + cells[0].1] = true;
    let mut reached = 1;
    while let Some((r, c)) = stack.pop() {
        for (nr, nc) in neighbours(m, r, c) {
            if !seen[nr * w + nc] {
                seen[nr * w + nc] = true;
                reached += 1;
                stack.push((nr, nc));
            }
        }
    }
    assert_eq!(
        reached,
        cells.len(),
        "floor not connected, {p:?}\n{}",
        m.entity_layer()
    );
    // Simplified mazes have no dead ends.
    for &(r, c) in &cells {
        assert!(
            neighbours(m, r, c).count() >= 2,
            "dead end ({r},{c}), {p:?}\n{}",
            m.entity_layer()
        );
    }
    // With 26 variations every room has its own letter: 5 P and 4 A in each.
    let mut letters: Vec<u8> = m
        .variations
        .iter()
        .copied()
        .filter(|&v| v != b'.')
        .collect();
    letters.sort_unstable();
    letters.dedup();
    assert!(!letters.is_empty(), "{p:?}");
    for &l in &letters {
        let count = |t: u8| {
            (0..h * w)
                .filter(|&i| m.variations[i] == l && m.entity[i] == t)
                .count()
        };
        assert_eq!(count(b'P'), 5, "room {} spawns, {p:?}", l as char);
        assert_eq!(count(b'A'), 4, "room {} objects, {p:?}", l as char);
    }
    let total = |t: u8| m.entity.iter().filter(|&&v| v == t).count();
    assert_eq!(total(b'P'), 5 * letters.len());
    assert_eq!(total(b'A'), 4 * letters.len());
}

#[test]
fn dmlab_mazes_have_the_stated_properties() {
    for size in [7, 11, 15, 17, 19, 21] {
        for seed in 0..150u64 {
            let seed = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15); // spread over all of u64
            for (rooms, max) in [(4, 5), (9, 3)] {
                let p = dmlab(size, rooms, max, seed);
                let m = generate(&p).unwrap();
                check(&m, &p);
                // Entity layer does not depend on max_variations; 5 variations use
                // min(rooms, 5) letters.
                let m5 = generate(&MazeParams {
                    max_variations: 5,
                    ..p.clone()
                })
                .unwrap();
                assert_eq!(m.entity, m5.entity);
                let distinct = |v: &[u8]| {
                    let mut l: Vec<u8> = v.iter().copied().filter(|&c| c != b'.').collect();
                    l.sort_unstable();
                    l.dedup();
                    l.len()
                };
                assert_eq!(distinct(&m5.variations), distinct(&m.variations).min(5));
            }
        }
    }
}

#[test]
fn dmlab_large_17_always_has_nine_rooms() {
    for seed in 0..200u64 {
        let m = generate(&dmlab(17, 9, 3, seed)).unwrap();
        assert_eq!(
            m.entity.iter().filter(|&&v| v == b'A').count(),
            36,
            "seed {seed}"
        );
    }
}

#[test]
fn same_seed_same_maze_and_layers_are_text() {
    let p = dmlab(15, 4, 5, 77);
    let (a, b) = (generate(&p).unwrap(), generate(&p).unwrap());
    assert_eq!(a, b);
    let text = a.entity_layer();
    assert_eq!(text.len(), 15 * 16);
    assert!(text.split_terminator('\n').all(|row| row.len() == 15));
    assert_eq!(a.variations_layer().lines().count(), 15);
    assert_ne!(generate(&dmlab(15, 4, 5, 78)).unwrap(), a);
    assert_eq!(a.at(15, 0), 0);
}

#[test]
fn doors_are_h_or_i_between_open_cells() {
    let mut doors = 0;
    for seed in 0..50 {
        let p = MazeParams {
            has_doors: true,
            extra_connection_probability: 0.3,
            ..dmlab(15, 4, 5, seed)
        };
        let m = generate(&p).unwrap();
        for r in 1..m.height - 1 {
            for c in 1..m.width - 1 {
                match m.at(r, c) {
                    // `H` separates cells above/below, `I` cells left/right.
                    b'H' => assert!(open(&m, r - 1, c) && open(&m, r + 1, c)),
                    b'I' => assert!(open(&m, r, c - 1) && open(&m, r, c + 1)),
                    _ => continue,
                }
                doors += 1;
            }
        }
    }
    assert!(doors > 50);
}
