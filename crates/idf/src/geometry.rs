//! What a model's geometry says that the KPIs need: its floor area.

use crate::Object;

/// The floor area of the model's zones, m²: the area of every floor
/// surface given by its vertices (`BuildingSurface:Detailed` of type
/// Floor, `Floor:Detailed`), times its zone's multiplier, leaving out the
/// zones that are not part of the total floor area (an attic). None when
/// the model has no such surface (a model drawn with the simple `Floor:*`
/// objects names its area in its description instead).
pub fn floor_area_m2(objects: &[Object]) -> Option<f64> {
    // A Zone's Multiplier is field 7 and its Part of Total Floor Area
    // field 13 (EnergyPlus 25.2's IDD).
    let multiplier = |zone: Option<&str>| {
        let zone = zone.and_then(|zone| {
            objects.iter().find(|o| o.is("Zone") && o.name().is_some_and(|n| n.eq_ignore_ascii_case(zone)))
        });
        if zone.and_then(|zone| zone.field(12)).is_some_and(|part| part.eq_ignore_ascii_case("No")) {
            return 0.0;
        }
        zone.and_then(|zone| zone.field(6)).and_then(|m| m.parse::<f64>().ok()).unwrap_or(1.0)
    };
    let mut area = None;
    for (zone, floor) in floors(objects) {
        area = Some(area.unwrap_or(0.0) + floor * multiplier(zone));
    }
    area
}

/// The floor area of one zone, m²: its floor surfaces given by their
/// vertices, times its multiplier (whether or not it is part of the total
/// floor area). None when the zone has no such surface.
pub fn zone_floor_area_m2(objects: &[Object], zone: &str) -> Option<f64> {
    let named = |name: Option<&str>| name.is_some_and(|name| name.eq_ignore_ascii_case(zone));
    let multiplier = objects
        .iter()
        .find(|o| o.is("Zone") && named(o.name()))?
        .field(6)
        .and_then(|m| m.parse::<f64>().ok())
        .unwrap_or(1.0);
    let mut area = None;
    for (_, floor) in floors(objects).filter(|(surface_zone, _)| named(*surface_zone)) {
        area = Some(area.unwrap_or(0.0) + floor * multiplier);
    }
    area
}

/// Each floor surface given by its vertices, with its zone's name and its
/// area. `BuildingSurface:Detailed` has its vertices after field 11 (Number
/// of Vertices) and its Zone Name at field 4; `Floor:Detailed` after field
/// 10, at field 3.
fn floors(objects: &[Object]) -> impl Iterator<Item = (Option<&str>, f64)> {
    objects.iter().filter_map(|object| {
        let (zone, vertices) = if object.is("BuildingSurface:Detailed")
            && object.field(1).is_some_and(|kind| kind.eq_ignore_ascii_case("Floor"))
        {
            (object.field(3), object.fields.get(11..))
        } else if object.is("Floor:Detailed") {
            (object.field(2), object.fields.get(10..))
        } else {
            return None;
        };
        Some((zone, polygon_area(&vertices.and_then(points)?)))
    })
}

fn points(fields: &[String]) -> Option<Vec<[f64; 3]>> {
    let numbers: Vec<f64> = fields.iter().map(|f| f.trim().parse().ok()).collect::<Option<_>>()?;
    (numbers.len() >= 9 && numbers.len() % 3 == 0).then(|| numbers.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// A planar polygon's area by Newell's method, whatever its orientation.
fn polygon_area(points: &[[f64; 3]]) -> f64 {
    let mut normal = [0.0; 3];
    for (i, a) in points.iter().enumerate() {
        let b = points[(i + 1) % points.len()];
        normal[0] += (a[1] - b[1]) * (a[2] + b[2]);
        normal[1] += (a[2] - b[2]) * (a[0] + b[0]);
        normal[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    0.5 * (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Guards the area weights of multi-zone comfort: each zone's own floors
    /// times its multiplier; a name that is no zone, or a zone with no floor
    /// drawn by vertices, has none.
    #[test]
    fn a_zones_floor_area_is_its_own_floors_times_its_multiplier() {
        let idf = "Zone, EAST, 0, 0, 0, 0, 1, 3;\nZone, WEST;\nZone, ROOF;\n\
                   BuildingSurface:Detailed, E Floor, Floor, F, EAST, , Ground, , NoSun, NoWind, , 4,\n\
                   0, 0, 0,   0, 5, 0,   4, 5, 0,   4, 0, 0;\n\
                   Floor:Detailed, W Floor, F, WEST, , Ground, , NoSun, NoWind, , 3,  0, 0, 0,   0, 2, 0,   2, 0, 0;\n";
        let objects = crate::objects(idf).unwrap();
        let areas = ["east", "WEST", "ROOF", "Nowhere"].map(|zone| zone_floor_area_m2(&objects, zone));
        assert_eq!(areas, [Some(60.0), Some(2.0), None, None]);
    }

    #[test]
    fn floor_areas_are_summed_over_floors_and_zone_multipliers() {
        for (label, idf, area) in [
            (
                "the office's 10 m by 10 m floor",
                "Zone, OFFICE, 0, 0, 0, 0, 1, 1, 3, 300;\n\
                 BuildingSurface:Detailed, Office Floor, Floor, Floor, OFFICE, , Adiabatic, , NoSun, NoWind, , 4,\n\
                 0, 0, 0,   0, 10, 0,   10, 10, 0,   10, 0, 0;\n\
                 BuildingSurface:Detailed, Office Roof, Roof, Roof, OFFICE, , Outdoors, , SunExposed, WindExposed, , 4,\n\
                 0, 0, 3,   10, 0, 3,   10, 10, 3,   0, 10, 3;",
                Some(100.0),
            ),
            (
                "a triangle and a 3-times zone",
                "Zone, A, 0, 0, 0, 0, 1, 3;\n\
                 Floor:Detailed, A Floor, Floor, A, , Ground, , NoSun, NoWind, , 3,  0, 0, 0,  4, 0, 0,  0, 2, 0;\n\
                 Zone, B;\n\
                 BuildingSurface:Detailed, B Floor, floor, Floor, B, , Ground, , NoSun, NoWind, , autocalculate,\n\
                 0, 0, 0,  0, 5, 0,  2, 5, 0,  2, 0, 0;",
                Some(4.0 * 3.0 + 10.0),
            ),
            (
                "an attic, not part of the total floor area",
                "Zone, Attic, 0, 0, 0, 0, 1, 1, , , autocalculate, , , No;\n\
                 Zone, Office;\n\
                 BuildingSurface:Detailed, Attic Floor, Floor, Ceiling, Attic, , Surface, , NoSun, NoWind, , 4,\n\
                 0, 0, 3,  0, 10, 3,  10, 10, 3,  10, 0, 3;\n\
                 BuildingSurface:Detailed, Office Floor, Floor, Floor, Office, , Ground, , NoSun, NoWind, , 4,\n\
                 0, 0, 0,  0, 10, 0,  10, 10, 0,  10, 0, 0;",
                Some(100.0),
            ),
            ("no floor given by its vertices", "Zone, A;\nFloor:Adiabatic, A Floor, Floor, A, , 0, 0, 0, 0, 0, 10, 10;", None),
        ] {
            let objects = crate::objects(idf).unwrap();
            assert_eq!(floor_area_m2(&objects), area, "{label}");
        }
    }
}
