"""RocketPy 1.13's MonteCarlo of the RocketPy-defined Phoenix-1B-like vehicle of
data/validation/rocketpy/ (its README; the same vehicle as case-80-x1.toml) under the dispersion
of data/validation/rocketpy/montecarlo.toml, for the cross-check in docs/montecarlo.md section 5:

    total impulse       normal, sigma 3 %     (karman: thrust_scale, sigma 0.03)
    dry mass            normal, sigma 2 %     (karman: "mass.dry_mass", sigma 0.7562 kg)
    power-off drag      normal factor, 10 %   (karman: drag_power_off_scale, sigma 0.1)
    power-on drag       normal factor, 10 %   (karman: drag_power_on_scale, sigma 0.1)
    inclination         normal, sigma 1 deg   (karman: elevation_deg, sigma 1)

Usage: pip install rocketpy==1.13.0; python3 scripts/montecarlo_rocketpy.py N SEED
Prints one JSON line (n, seed, mean, sigma and percentiles of apogee, apogee time, rail-exit
speed); the repository keeps it as data/validation/rocketpy/rocketpy-montecarlo.json.
Reads the PyROPS thrust curve and RASAero table from ../shared/reference/data/phoenix1b_pyrops/
beside the repository, as generate.py does."""
import csv, json, os, sys, tempfile
import numpy as np
from rocketpy import Environment, GenericMotor, Rocket, Flight
from rocketpy import MonteCarlo
from rocketpy.stochastic import (StochasticEnvironment, StochasticFlight, StochasticGenericMotor,
                                 StochasticNoseCone, StochasticRocket, StochasticTrapezoidalFins)

n = int(sys.argv[1]) if len(sys.argv) > 1 else 500
seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1
here = os.path.dirname(os.path.abspath(__file__))
D = os.path.join(here, "..", "..", "shared", "reference", "data", "phoenix1b_pyrops") + "/"
t, F = [], []
for r in csv.DictReader(open(D + "thrust_curve_hybrid_pyrops_default.csv")):
    t.append(float(r["time_s"])); F.append(float(r["thrust_N"]))
aero = [r for r in csv.DictReader(open(D + "rasaero_P1BIIr_aero.csv")) if float(r["alpha_deg"]) == 0.0]
off = [(float(r["mach"]), float(r["CD_power_off"])) for r in aero]
on = [(float(r["mach"]), float(r["CD_power_on"])) for r in aero]

env = Environment(latitude=0.0, longitude=0.0, elevation=0.0)
env.set_atmospheric_model(type="standard_atmosphere")
motor = GenericMotor(thrust_source=list(zip(t, F)), burn_time=(t[0], t[-1]), chamber_radius=0.075, chamber_height=2.4,
                     chamber_position=1.2, propellant_initial_mass=28.084, nozzle_radius=np.sqrt(0.007056/np.pi),
                     dry_mass=0.0, dry_inertia=(0, 0, 0), center_of_dry_mass_position=0.0, nozzle_position=0.0,
                     coordinate_system_orientation="nozzle_to_combustion_chamber", interpolation_method="linear")
rocket = Rocket(radius=0.085, mass=37.81, inertia=(218.99, 218.99, 0.196), power_off_drag=off, power_on_drag=on,
                center_of_mass_without_motor=1.966, coordinate_system_orientation="nose_to_tail")
rocket.add_motor(motor, position=4.908)
nose = rocket.add_nose(length=0.87724, kind="vonKarman", position=0.0)
fin_position = 4.908 - 0.37758 - 0.14198
fins = rocket.add_trapezoidal_fins(n=4, root_chord=0.37758, tip_chord=0.11651, span=0.124, position=fin_position,
                                   sweep_length=0.26107)
buttons = rocket.set_rail_buttons(upper_button_position=3.0, lower_button_position=4.5)
flight = Flight(rocket=rocket, environment=env, rail_length=12.39, inclination=80.0, heading=0.0,
                terminate_on_apogee=True)

s_env = StochasticEnvironment(environment=env)
s_motor = StochasticGenericMotor(motor, total_impulse=(motor.total_impulse, 0.03 * motor.total_impulse))
s_rocket = StochasticRocket(rocket, mass=(37.81, 0.02 * 37.81),
                            power_off_drag_factor=(1.0, 0.1), power_on_drag_factor=(1.0, 0.1))
# (a bare number as a position is read as its standard deviation: positions are (value, 0))
s_rocket.add_motor(s_motor, position=(4.908, 0.0))
s_rocket.add_nose(StochasticNoseCone(nose), position=(0.0, 0.0))
s_rocket.add_trapezoidal_fins(StochasticTrapezoidalFins(fins), position=(fin_position, 0.0))
s_rocket.set_rail_buttons(buttons, lower_button_position=(4.5, 0.0))
s_flight = StochasticFlight(flight, inclination=(80.0, 1.0))

out = tempfile.mkdtemp()
mc = MonteCarlo(filename=os.path.join(out, "p1b"), environment=s_env, rocket=s_rocket, flight=s_flight,
                export_list=["apogee", "apogee_time", "out_of_rail_velocity"])
np.random.seed(seed)
for m in (s_env, s_motor, s_rocket, s_flight):
    m._set_stochastic(seed)
mc.simulate(number_of_simulations=n, append=False)
rows = [json.loads(l) for l in open(os.path.join(out, "p1b.outputs.txt")) if l.strip()]
res = dict(n=len(rows), seed=seed)
for k in ("apogee", "apogee_time", "out_of_rail_velocity"):
    v = np.array([r[k] for r in rows])
    res[k] = dict(mean=float(v.mean()), sigma=float(v.std(ddof=1)),
                  p5=float(np.percentile(v, 5)), p50=float(np.percentile(v, 50)), p95=float(np.percentile(v, 95)))
print(json.dumps(res))
