//! Invalid parameters give a `MazeError` naming the parameter, its value and the
//! allowed range, never a panic.

use maze::{generate, MazeError, MazeParams};

fn err(p: MazeParams) -> (String, String) {
    match generate(&p) {
        Err(e @ MazeError::Invalid { name, .. }) => (name.to_string(), e.to_string()),
        Ok(_) => panic!("accepted {p:?}"),
    }
}

#[test]
fn each_bad_parameter_is_named_with_its_value_and_range() {
    let d = MazeParams::default();
    let cases: Vec<(MazeParams, &str, &str, &str)> = vec![
        (
            MazeParams {
                height: 10,
                ..d.clone()
            },
            "height",
            "10",
            "odd",
        ),
        (
            MazeParams {
                width: 0,
                ..d.clone()
            },
            "width",
            "0",
            "3..=127",
        ),
        (
            MazeParams {
                width: 1,
                ..d.clone()
            },
            "width",
            "1",
            "3..=127",
        ),
        (
            MazeParams {
                height: 129,
                ..d.clone()
            },
            "height",
            "129",
            "3..=127",
        ),
        (
            MazeParams {
                room_min_size: 0,
                ..d.clone()
            },
            "room_min_size",
            "0",
            "at least 1",
        ),
        (
            MazeParams {
                room_min_size: 7,
                ..d.clone()
            },
            "room_min_size",
            "7",
            "room_max_size (= 5)",
        ),
        (
            MazeParams {
                room_min_size: 3,
                room_max_size: 11,
                ..d.clone()
            },
            "room_max_size",
            "11",
            "3..=10",
        ),
        (
            MazeParams {
                height: 7,
                width: 21,
                room_min_size: 7,
                room_max_size: 7,
                ..d.clone()
            },
            "room_max_size",
            "7",
            "7×21",
        ),
        (
            MazeParams {
                extra_connection_probability: 1.5,
                ..d.clone()
            },
            "extra_connection_probability",
            "1.5",
            "[0, 1]",
        ),
        (
            MazeParams {
                extra_connection_probability: -0.1,
                ..d.clone()
            },
            "extra_connection_probability",
            "-0.1",
            "[0, 1]",
        ),
        (
            MazeParams {
                extra_connection_probability: f64::NAN,
                ..d.clone()
            },
            "extra_connection_probability",
            "NaN",
            "[0, 1]",
        ),
        (
            MazeParams {
                max_variations: 0,
                ..d.clone()
            },
            "max_variations",
            "0",
            "1..=26",
        ),
        (
            MazeParams {
                max_variations: 27,
                ..d.clone()
            },
            "max_variations",
            "27",
            "1..=26",
        ),
        (
            MazeParams {
                spawn_token: b'\n',
                ..d.clone()
            },
            "spawn_token",
            "'\\n'",
            "printable ASCII",
        ),
        (
            MazeParams {
                object_token: b'*',
                ..d.clone()
            },
            "object_token",
            "'*'",
            "printable ASCII",
        ),
        (
            MazeParams {
                object_token: b' ',
                ..d.clone()
            },
            "object_token",
            "' '",
            "printable ASCII",
        ),
        (
            MazeParams {
                spawn_token: 0xE9,
                ..d.clone()
            },
            "spawn_token",
            "'é'",
            "printable ASCII",
        ),
        (
            MazeParams {
                retry_count: 1 << 40,
                ..d.clone()
            },
            "retry_count",
            "1099511627776",
            "0..=2147483647",
        ),
    ];
    for (p, name, value, allowed) in cases {
        let (got_name, msg) = err(p);
        assert_eq!(got_name, name, "{msg}");
        assert!(
            msg.contains(name) && msg.contains(value) && msg.contains(allowed),
            "{msg}"
        );
    }
}

#[test]
fn edge_values_labmaze_accepts_are_accepted() {
    let d = MazeParams::default();
    for p in [
        MazeParams {
            height: 3,
            width: 3,
            room_min_size: 1,
            room_max_size: 2,
            ..d.clone()
        },
        MazeParams {
            room_min_size: 4,
            room_max_size: 10,
            ..d.clone()
        },
        MazeParams {
            retry_count: 0,
            ..d.clone()
        },
        MazeParams {
            max_rooms: 0,
            extra_connection_probability: 1.0,
            ..d.clone()
        },
        MazeParams {
            max_variations: 1,
            spawns_per_room: 1000,
            spawn_token: b'~',
            ..d.clone()
        },
        MazeParams {
            random_seed: u64::MAX,
            ..d.clone()
        },
    ] {
        let m = generate(&p).unwrap_or_else(|e| panic!("{p:?}: {e}"));
        assert_eq!(m.entity.len(), p.height * p.width);
    }
}

#[test]
fn no_parameter_combination_panics() {
    // A grid over small and out-of-range values: every call returns Ok or Err.
    let mut ok = 0;
    for size in [0, 1, 2, 3, 4, 5, 7, 9] {
        for (lo, hi) in [
            (0, 0),
            (1, 1),
            (1, 3),
            (2, 4),
            (3, 5),
            (5, 3),
            (3, 9),
            (9, 9),
        ] {
            for max_rooms in [0, 1, 4] {
                for var in [0, 1, 26, 27] {
                    let p = MazeParams {
                        height: size,
                        width: 9,
                        room_min_size: lo,
                        room_max_size: hi,
                        max_rooms,
                        max_variations: var,
                        spawns_per_room: 3,
                        has_doors: true,
                        extra_connection_probability: 0.5,
                        ..MazeParams::default()
                    };
                    if generate(&p).is_ok() {
                        ok += 1;
                    }
                }
            }
        }
    }
    assert!(ok > 50);
}
