"""RocketPy's SolidMotor for the motor of karman's test
`trajectory::solid_motor::tests::matches_rocketpy_solid_motor`: writes
data/validation/rocketpy/solid_motor.csv.

    pip install rocketpy==1.13.0   # the version the CSV was made with
    python3 scripts/solid_motor_reference.py > data/validation/rocketpy/solid_motor.csv

Two BATES grains (R 35 mm, r0 12 mm, h0 120 mm, 5 mm apart, 1800 kg/m^3) burning a
trapezoidal 1000 N s curve over 2 s, linear interpolation; motor dry mass 1.5 kg with
inertias (0.1, 0.1, 0.004) kg m^2. RocketPy's motor axis runs from the nozzle (z = 0)
forward; karman places the nozzle 2.0 m from the nose tip, so x = 2.0 - z.
Rows: the times at which RocketPy's ODE solver stopped. Columns: time; RocketPy's grain inner radius and height; propellant mass; the motor's mass,
centre of mass (karman's x) and inertias about it (I_11 transverse, I_33 axial).
"""

import sys

from rocketpy import SolidMotor

F = 1000.0 / 1.9
motor = SolidMotor(
    thrust_source=[[0.0, 0.0], [0.1, F], [1.9, F], [2.0, 0.0]],
    dry_mass=1.5,
    dry_inertia=(0.1, 0.1, 0.004),
    nozzle_radius=0.02,
    grain_number=2,
    grain_density=1800.0,
    grain_outer_radius=0.035,
    grain_initial_inner_radius=0.012,
    grain_initial_height=0.12,
    grain_separation=0.005,
    grains_center_of_mass_position=0.25,
    center_of_dry_mass_position=0.2,
    nozzle_position=0.0,
    interpolation_method="linear",
    coordinate_system_orientation="nozzle_to_combustion_chamber",
)

out = sys.stdout
out.write("time,inner_radius,height,propellant_mass,mass,cg,inertia_transverse,inertia_axial\n")
# at the times RocketPy's ODE solver stopped (LSODA, rtol 1e-11): between them RocketPy
# interpolates the grain shape linearly, which is not the burn but its sampling
for t in motor.grain_inner_radius.x_array:
    out.write(
        f"{t:.15e},{motor.grain_inner_radius(t):.12e},{motor.grain_height(t):.12e},"
        f"{motor.propellant_mass(t):.12e},{motor.total_mass(t):.12e},"
        f"{2.0 - motor.center_of_mass(t):.12e},{motor.I_11(t):.12e},{motor.I_33(t):.12e}\n"
    )
