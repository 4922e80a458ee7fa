//! The unit definitions every FMU of the project may use: SI base-unit exponents and the
//! display units offered for each. An FMU's XML declares exactly the units its variables use.

/// Exponents of kg, m, s, A, K, mol, rad (FMI's BaseUnit attributes; cd is never used).
#[derive(Clone, Copy, Debug)]
pub struct BaseUnit {
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub k: i32,
    pub mol: i32,
    pub rad: i32,
}

const fn base(kg: i32, m: i32, s: i32, a: i32, rad: i32) -> BaseUnit {
    BaseUnit {
        kg,
        m,
        s,
        a,
        k: 0,
        mol: 0,
        rad,
    }
}

/// A unit with temperature (and amount of substance) exponents.
const fn thermal(kg: i32, m: i32, s: i32, k: i32, mol: i32) -> BaseUnit {
    BaseUnit {
        kg,
        m,
        s,
        a: 0,
        k,
        mol,
        rad: 0,
    }
}

/// A display unit: display value = factor * value + offset (FMI's DisplayUnit).
#[derive(Clone, Copy, Debug)]
pub struct DisplayUnit {
    pub name: &'static str,
    pub factor: f64,
    pub offset: f64,
}

const fn du(name: &'static str, factor: f64) -> DisplayUnit {
    DisplayUnit {
        name,
        factor,
        offset: 0.0,
    }
}

impl DisplayUnit {
    /// The display value of `value` (in the unit).
    pub fn to_display(&self, value: f64) -> f64 {
        self.factor * value + self.offset
    }
}

#[derive(Clone, Copy, Debug)]
pub struct UnitDefinition {
    pub name: &'static str,
    pub base: BaseUnit,
    pub display: &'static [DisplayUnit],
}

const fn unit(
    name: &'static str,
    base: BaseUnit,
    display: &'static [DisplayUnit],
) -> UnitDefinition {
    UnitDefinition {
        name,
        base,
        display,
    }
}

/// One pound-force, N.
const LBF: f64 = 4.448_221_615_260_5;

pub const UNITS: &[UnitDefinition] = &[
    unit("1", base(0, 0, 0, 0, 0), &[du("%", 100.0)]),
    unit(
        "s",
        base(0, 0, 1, 0, 0),
        &[du("h", 1.0 / 3600.0), du("ms", 1e3), du("us", 1e6)],
    ),
    unit("m", base(0, 1, 0, 0, 0), &[du("km", 1e-3), du("mm", 1e3)]),
    unit("m2", base(0, 2, 0, 0, 0), &[du("mm2", 1e6)]),
    // US units as EPA publishes its road-load targets and test weights (exact conversions:
    // 1 mph = 0.44704 m/s, 1 lbf = 4.4482216152605 N, 1 lb = 0.45359237 kg).
    unit(
        "m/s",
        base(0, 1, -1, 0, 0),
        &[du("km/h", 3.6), du("mph", 1.0 / 0.44704)],
    ),
    unit("m/s2", base(0, 1, -2, 0, 0), &[]),
    unit(
        "rad",
        base(0, 0, 0, 0, 1),
        &[du("deg", 57.295_779_513_082_32)],
    ),
    unit(
        "rad/s",
        base(0, 0, -1, 0, 1),
        &[du("rpm", 9.549_296_585_513_72)],
    ),
    unit("kg", base(1, 0, 0, 0, 0), &[du("lb", 1.0 / 0.453_592_37)]),
    unit("kg.m2", base(1, 2, 0, 0, 0), &[]),
    unit("kg/m3", base(1, -3, 0, 0, 0), &[]),
    unit("N", base(1, 1, -2, 0, 0), &[du("lbf", 1.0 / LBF)]),
    // Coast-down coefficients B (N per m/s) and C (N per (m/s)^2).
    unit(
        "N.s/m",
        base(1, 0, -1, 0, 0),
        &[du("lbf/mph", 0.44704 / LBF)],
    ),
    unit(
        "N.s2/m2",
        base(1, -1, 0, 0, 0),
        &[du("lbf/mph2", 0.44704 * 0.44704 / LBF)],
    ),
    unit("N.m", base(1, 2, -2, 0, 0), &[]),
    unit("N.m.s/rad", base(1, 2, -1, 0, -1), &[]),
    unit("N.s", base(1, 1, -1, 0, 0), &[]),
    unit("N.s2", base(1, 1, 0, 0, 0), &[]),
    unit(
        "Pa",
        base(1, -1, -2, 0, 0),
        &[du("bar", 1e-5), du("kPa", 1e-3)],
    ),
    unit("W", base(1, 2, -3, 0, 0), &[du("kW", 1e-3)]),
    unit(
        "J",
        base(1, 2, -2, 0, 0),
        &[du("kWh", 1.0 / 3.6e6), du("Wh", 1.0 / 3600.0)],
    ),
    unit("A", base(0, 0, 0, 1, 0), &[]),
    unit("C", base(0, 0, 1, 1, 0), &[du("A.h", 1.0 / 3600.0)]),
    unit("V", base(1, 2, -3, -1, 0), &[]),
    unit("Ohm", base(1, 2, -3, -2, 0), &[du("mOhm", 1e3)]),
    unit("Ohm/s", base(1, 2, -4, -2, 0), &[]),
    unit("Ohm.m", base(1, 3, -3, -2, 0), &[]),
    unit("F", base(-1, -2, 4, 2, 0), &[]),
    unit("H", base(1, 2, -2, -2, 0), &[du("uH", 1e6)]),
    unit("Wb", base(1, 2, -2, -1, 0), &[]),
    // The thermal units of the battery's node and the cabin.
    unit(
        "K",
        thermal(0, 0, 0, 1, 0),
        &[DisplayUnit {
            name: "degC",
            factor: 1.0,
            offset: -273.15,
        }],
    ),
    unit("1/K", thermal(0, 0, 0, -1, 0), &[]),
    unit("J/K", thermal(1, 2, -2, -1, 0), &[du("kJ/K", 1e-3)]),
    unit("W/K", thermal(1, 2, -3, -1, 0), &[]),
    unit("W/(m2.K)", thermal(1, 0, -3, -1, 0), &[]),
    unit("J/mol", thermal(1, 2, -2, 0, -1), &[du("kJ/mol", 1e-3)]),
    unit("W/m2", thermal(1, 0, -3, 0, 0), &[]),
    unit("W/(K.s)", thermal(1, 2, -4, -1, 0), &[]),
];

pub fn find(name: &str) -> Option<&'static UnitDefinition> {
    UNITS.iter().find(|u| u.name == name)
}
