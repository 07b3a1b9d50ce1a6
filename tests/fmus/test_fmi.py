"""FMI behaviour of both FMUs: validation, the interface contract, errors, reset, determinism.

Covers fmus/MODEL.md §5.20 (identical seeds bit-identical, 5/10/20 ms communication steps
agree noise-free, no NaN at TPS = 0 / the choke boundary / reverse flow, fpw_eff >= 0) and
the fmi2Error paths (bad communication step, unknown value reference, non-tunable parameter
after initialisation, outputs, NULL arrays, unsupported capabilities).
"""

from __future__ import annotations

import ctypes
import re
import zipfile
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

H = 0.01

# fmus/INTERFACE.md: name -> causality (the bench relies on exactly these)
ENGINE_CONTRACT = {
    "TPS": "input", "fpw": "input", "SA": "input", "VIgnition": "input", "rpm_setpoint": "input",
    "p_amb": "input", "T_amb": "input",
    "seed": "parameter", "noise_enable": "parameter", "afr_noise_std": "parameter",
    "map_noise_std": "parameter", "maf_noise_rel": "parameter", "texh_noise_std": "parameter",
    "internal_step": "parameter", "rpm_start": "parameter", "Tcool_start": "parameter",
    "deadtime_scale": "parameter", "wallwet_X": "parameter", "wallwet_tau": "parameter",
    "afr_sensor_bias": "parameter", "bias_onset": "parameter", "bias_ramp": "parameter",
    "bias_duration": "parameter", "injector_gain": "parameter", "clog_onset": "parameter",
    "clog_ramp": "parameter", "clog_duration": "parameter",
    "afr": "output", "afr_true": "output", "torque": "output", "maf": "output", "map": "output",
    "rpm": "output", "Tcool": "output", "Texh": "output", "fpw_eff": "output",
    "transport_delay": "output", "m_film": "output", "lambda_cyl": "output",
    "injector_gain_active": "output", "afr_sensor_bias_active": "output", "maf_true": "output",
    "map_true": "output",
}
ECU_CONTRACT = {
    "maf": "input", "rpm": "input", "map": "input", "afr": "input", "VIgnition": "input",
    "Tcool": "input", "SA_offset": "input", "fuel_multiplier": "input",
    "closed_loop": "parameter", "trim_limit": "parameter", "kp": "parameter", "ki_scale": "parameter",
    "ltft_tau": "parameter", "ltft_enable": "parameter", "wallwet_comp": "parameter",
    "wallwet_X_factor": "parameter", "afr_target": "parameter", "task_period": "parameter",
    "fpw": "output", "SA": "output", "stft": "output", "ltft": "output", "trim_total": "output",
    "fuel_cmd": "output",
}
UNITS = {"TPS": "%", "fpw": "ms", "SA": "deg", "VIgnition": "V", "rpm_setpoint": "rpm", "p_amb": "kPa",
         "T_amb": "degC", "map": "kPa", "maf": "g/s", "torque": "N.m", "Tcool": "degC", "Texh": "degC",
         "transport_delay": "s", "m_film": "g", "fpw_eff": "ms", "internal_step": "s"}
DEFAULTS = {"afr_noise_std": 0.03, "map_noise_std": 0.3, "maf_noise_rel": 0.005, "texh_noise_std": 2.0,
            "internal_step": 0.001, "rpm_start": 650.0, "Tcool_start": 90.0, "deadtime_scale": 1.1,
            "wallwet_X": 1.0, "wallwet_tau": 1.0, "afr_sensor_bias": 0.0, "injector_gain": 1.0,
            "p_amb": 101.325, "T_amb": 25.0}
ECU_DEFAULTS = {"trim_limit": 0.25, "kp": 0.25, "ki_scale": 1.0, "ltft_tau": 30.0,
                "wallwet_X_factor": 0.75, "afr_target": 14.7, "task_period": 0.01, "fuel_multiplier": 1.0}


@pytest.mark.parametrize("name", ["engine", "ecu"])
def test_validate_fmu_reports_no_problems(fmu_paths, name):
    assert validate_fmu(str(fmu_paths[name])) == []


@pytest.mark.parametrize("name,contract,defaults", [("engine", ENGINE_CONTRACT, DEFAULTS),
                                                    ("ecu", ECU_CONTRACT, ECU_DEFAULTS)])
def test_interface_contract(fmu_paths, name, contract, defaults):
    """Every INTERFACE.md name exists with its causality, start value and unit; all described."""
    with zipfile.ZipFile(fmu_paths[name]) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
        files = set(z.namelist())
    svs = {sv.get("name"): sv for sv in root.iter("ScalarVariable")}
    for var, caus in contract.items():
        assert var in svs, f"{name}: {var} missing"
        assert svs[var].get("causality") == caus, var
    for var, start in defaults.items():
        assert float(svs[var][0].get("start")) == start, var
    if name == "engine":
        for var, unit in UNITS.items():
            assert svs[var][0].get("unit") == unit, var
    assert all(sv.get("description") for sv in svs.values())
    assert root.get("guid") and root.find("UnitDefinitions") is not None
    srcs = [f.get("name") for f in root.iter("File")]
    assert "model.c" in srcs and "fmi2_glue.c" in srcs
    assert {f"sources/{s}" for s in srcs} <= files
    assert f"binaries/linux64/{name}.so" in files and "sources/fmu_guid.h" in files
    cs = root.find("CoSimulation")
    assert cs.get("canGetAndSetFMUstate") == "false"


def test_engine_parameter_and_input_variability(fmu_paths):
    with zipfile.ZipFile(fmu_paths["engine"]) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    for sv in root.iter("ScalarVariable"):
        if sv.get("causality") == "input":
            assert sv.get("variability") == "continuous"
        if sv.get("causality") == "output":
            assert sv.get("initial") == "calculated" and sv[0].get("start") is None


# ---------------------------------------------------------------- errors


def _last_error(sim) -> str:
    errs = [m for s, m in sim.messages if s >= 3]
    assert errs, "no error was logged"
    return errs[-1]


def test_bad_communication_step_is_an_error_and_recoverable(engine_sim):
    engine_sim.start(noise_enable=False)
    with pytest.raises(FMICallException):
        engine_sim.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.0105)
    assert "integer multiple" in _last_error(engine_sim)
    engine_sim.step(H)  # the instance is still usable
    assert engine_sim.t == pytest.approx(H)
    with pytest.raises(FMICallException):
        engine_sim.fmu.doStep(currentCommunicationPoint=0.5, communicationStepSize=H)
    assert "does not match" in _last_error(engine_sim)


def test_ecu_step_must_be_task_multiple(ecu_sim):
    ecu_sim.start()
    with pytest.raises(FMICallException):
        ecu_sim.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.015)
    assert "task_period" in _last_error(ecu_sim)
    ecu_sim.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.02)  # two tasks


@pytest.mark.parametrize("which", ["engine", "ecu"])
def test_unknown_value_reference(engine_sim, ecu_sim, which):
    sim = engine_sim if which == "engine" else ecu_sim
    sim.start()
    with pytest.raises(FMICallException):
        sim.fmu.getReal([9999])
    assert "unknown value reference 9999" in _last_error(sim)
    with pytest.raises(FMICallException):
        sim.fmu.setReal([9999], [1.0])
    with pytest.raises(FMICallException):  # a Boolean is not a Real
        sim.fmu.getReal([sim.vr["noise_enable" if which == "engine" else "closed_loop"]])


def test_setting_outputs_and_fixed_parameters(engine_sim, ecu_sim):
    engine_sim.start()
    with pytest.raises(FMICallException):
        engine_sim.fmu.setReal([engine_sim.vr["afr"]], [1.0])
    assert "output" in _last_error(engine_sim)
    with pytest.raises(FMICallException):
        engine_sim.fmu.setReal([engine_sim.vr["injector_gain"]], [0.7])
    assert "not tunable" in _last_error(engine_sim)
    with pytest.raises(FMICallException):
        engine_sim.fmu.setInteger([engine_sim.vr["seed"]], [3])
    engine_sim.set(TPS=20.0)  # inputs are fine
    ecu_sim.start()
    ecu_sim.set(trim_limit=0.45, closed_loop=False)  # tunable
    with pytest.raises(FMICallException):
        ecu_sim.fmu.setReal([ecu_sim.vr["task_period"]], [0.02])
    with pytest.raises(FMICallException):
        engine_sim.fmu.setReal([engine_sim.vr["TPS"]], [float("nan")])


def test_invalid_parameter_rejected_at_initialisation(engine_sim):
    engine_sim.fmu.reset()
    engine_sim.fmu.setupExperiment(startTime=0.0)
    engine_sim.fmu.enterInitializationMode()
    engine_sim.set(internal_step=-0.001)
    with pytest.raises(FMICallException):
        engine_sim.fmu.exitInitializationMode()
    assert "internal_step" in _last_error(engine_sim)
    engine_sim.start()  # reset recovers the instance


def test_null_arrays_and_unsupported_functions(engine_sim):
    engine_sim.start()
    dll, comp = engine_sim.fmu.dll, ctypes.c_void_p(engine_sim.fmu.component)
    dll.fmi2GetReal.restype = ctypes.c_int
    assert dll.fmi2GetReal(comp, None, ctypes.c_size_t(1), None) == 3
    assert "NULL" in _last_error(engine_sim)
    dll.fmi2GetFMUstate.restype = ctypes.c_int
    state = ctypes.c_void_p()
    assert dll.fmi2GetFMUstate(comp, ctypes.byref(state)) == 3
    assert "canGetAndSetFMUstate" in _last_error(engine_sim)
    dll.fmi2CancelStep.restype = ctypes.c_int
    assert dll.fmi2CancelStep(comp) == 3
    dll.fmi2GetDirectionalDerivative.restype = ctypes.c_int
    assert dll.fmi2GetDirectionalDerivative(comp, None, ctypes.c_size_t(0), None, ctypes.c_size_t(0),
                                            None, None) == 3
    dll.fmi2GetRealStatus.restype = ctypes.c_int
    t = ctypes.c_double(-1.0)
    engine_sim.step(H, 3)
    assert dll.fmi2GetRealStatus(comp, ctypes.c_int(2), ctypes.byref(t)) == 0  # fmi2LastSuccessfulTime
    assert t.value == pytest.approx(0.03)
    dll.fmi2GetTypesPlatform.restype = ctypes.c_char_p
    dll.fmi2GetVersion.restype = ctypes.c_char_p
    assert dll.fmi2GetTypesPlatform() == b"default" and dll.fmi2GetVersion() == b"2.0"


def test_wrong_guid_and_wrong_state(engine_sim, unzipped):
    bad = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzipped["engine"],
                    modelIdentifier="engine", instanceName="bad")
    with pytest.raises(Exception):
        bad.instantiate()
    engine_sim.fmu.reset()
    with pytest.raises(FMICallException):  # doStep before initialisation
        engine_sim.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    assert "state" in _last_error(engine_sim)
    engine_sim.start()


# ---------------------------------------------------------------- reset, determinism, robustness

OUT = ["afr", "afr_true", "map", "maf", "rpm", "torque", "Texh", "Tcool", "m_film", "fpw_eff"]


def _excited_run(sim, seed, noise=True, h=H, duration=4.0, **params):
    sim.start(seed=seed, noise_enable=noise, TPS=5.0, rpm_setpoint=900, rpm_start=900, fpw=4.5, **params)

    def inputs(t):
        return {"TPS": 5.0 if t < 1.0 - 1e-9 else 18.0, "fpw": 4.5 if t < 2.0 - 1e-9 else 6.5,
                "rpm_setpoint": 900.0 if t < 3.0 - 1e-9 else 1400.0}

    return sim.run(duration, h, OUT, inputs)


def test_reset_reuse_gives_identical_runs(engine_sim):
    a = _excited_run(engine_sim, seed=11, injector_gain=0.8)
    b = _excited_run(engine_sim, seed=11, injector_gain=0.8)
    for k in OUT:
        assert np.array_equal(a[k], b[k]), k
    engine_sim.fmu.reset()
    engine_sim.fmu.setupExperiment(startTime=0.0)
    engine_sim.fmu.enterInitializationMode()
    assert engine_sim.get("injector_gain") == 1.0  # start values restored
    engine_sim.fmu.exitInitializationMode()


def test_ecu_reset_reuse(ecu_sim):
    def run():
        ecu_sim.start()
        return ecu_sim.run(3.0, H, ["fpw", "stft", "ltft"], lambda t: {"afr": 15.5, "maf": 20.0, "rpm": 1500.0})
    a, b = run(), run()
    assert a["stft"][-1] > 0.05  # lean -> the trim moved (so there is state to reset)
    for k in ("fpw", "stft", "ltft"):
        assert np.array_equal(a[k], b[k])


def test_identical_seeds_bit_identical_and_seeds_differ(engine_sim):
    a = _excited_run(engine_sim, seed=3)
    b = _excited_run(engine_sim, seed=3)
    c = _excited_run(engine_sim, seed=4)
    for k in ("afr", "map", "maf", "Texh"):
        assert np.array_equal(a[k], b[k])
        assert not np.array_equal(a[k], c[k])
    # the noise has the documented size (afr 0.03, map 0.3 kPa)
    d = _excited_run(engine_sim, seed=3, noise=False)
    assert np.std(a["afr"] - d["afr"]) == pytest.approx(0.03, rel=0.2)
    assert np.std(a["map"] - d["map"]) == pytest.approx(0.3, rel=0.2)


def test_communication_steps_agree_noise_free(engine_sim):
    runs = {h: _excited_run(engine_sim, seed=1, noise=False, h=h) for h in (0.005, 0.01, 0.02)}
    ref = runs[0.02]
    for h, r in runs.items():
        every = int(round(0.02 / h))
        for k in OUT:
            np.testing.assert_allclose(r[k][every - 1::every], ref[k], rtol=1e-12, atol=1e-12, err_msg=f"{h} {k}")


def test_no_nan_at_tps0_choke_and_reverse_flow(engine_sim):
    # TPS = 0 and no bypass air: the manifold empties towards vacuum
    engine_sim.start(TPS=0.0, A_iac=0.0, noise_enable=False, fpw=0.0)
    r = engine_sim.run(3.0, H, OUT + ["maf_true", "lambda_cyl"])
    assert all(np.all(np.isfinite(r[k])) for k in r)
    assert r["map"][-1] < 10.0 and np.all(r["fpw_eff"] == 0.0)
    # around the choke boundary: fine TPS sweep where map/p_amb crosses 0.528
    engine_sim.start(TPS=6.0, rpm_setpoint=1500, rpm_start=1500, noise_enable=False)
    r = engine_sim.run(4.0, H, ["map_true", "maf_true"], lambda t: {"TPS": 6.0 + 4.0 * t})
    ratio = r["map_true"] / 101.325
    assert ratio.min() < 0.528 < ratio.max()
    assert np.all(np.isfinite(r["maf_true"])) and np.all(np.diff(r["maf_true"]) > 0)
    # reverse flow: WOT, then ambient pressure drops below the manifold pressure
    engine_sim.start(TPS=100.0, rpm_setpoint=3000, rpm_start=3000, noise_enable=False, fpw=12.0)
    engine_sim.step(H, 50)
    r = engine_sim.run(1.0, 0.001, OUT + ["maf_true", "map_true"], lambda t: {"p_amb": 60.0})
    assert all(np.all(np.isfinite(r[k])) for k in r)
    assert r["maf_true"][0] < 0.0  # air leaves through the throttle for a few ms
    assert r["map_true"][-1] == pytest.approx(60.0, abs=2.0)


def test_fpw_below_dead_time(engine_sim):
    """fpw_eff = max(0, fpw - t_dead) >= 0; fuel cut gives lambda at its saturation, no NaN."""
    engine_sim.start(fpw=0.5, noise_enable=False, VIgnition=12.0)
    r = engine_sim.run(1.0, H, ["fpw_eff", "afr", "lambda_cyl", "torque"])
    assert np.all(r["fpw_eff"] == 0.0)
    assert np.all(np.isfinite(r["afr"])) and r["lambda_cyl"][-1] == 4.0
    assert r["torque"][-1] < 0.0  # motoring


def test_internal_step_parameter(engine_sim):
    """A 0.5 ms internal step is accepted and gives (nearly) the same steady answer."""
    def steady(hi):
        engine_sim.start(TPS=15, rpm_setpoint=2000, rpm_start=2000, noise_enable=False, internal_step=hi,
                         fpw=7.0)
        engine_sim.step(H, 300)
        return engine_sim.get("afr"), engine_sim.get("map")
    a, b = steady(0.001), steady(0.0005)
    assert a[0] == pytest.approx(b[0], rel=1e-4) and a[1] == pytest.approx(b[1], rel=1e-5)
    engine_sim.start(internal_step=0.003)
    with pytest.raises(FMICallException):
        engine_sim.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    assert re.search(r"not an integer multiple of internal_step", _last_error(engine_sim))
