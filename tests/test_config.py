"""Case configuration: defaults, validation with clear messages, overrides, TOML I/O."""

from __future__ import annotations

import math
import string

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fibredyn import config as cf
from fibredyn.config import CaseConfig, ConfigError, apply_overrides, config_from_dict
from fibredyn.materials import pan_table1
from fibredyn.procedures.deposit import DepositionOptions
from fibredyn.procedures.tensile import TensileOptions


def _err(overrides=None, data=None) -> str:
    with pytest.raises(ConfigError) as ei:
        if data is not None:
            config_from_dict(data)
        else:
            apply_overrides(CaseConfig(), overrides)
    return str(ei.value)


# ----------------------------------------------------------------------------- defaults
def test_defaults_are_the_papers_case_2():
    c = CaseConfig()
    pan = pan_table1()
    m = c.to_materials()[0]
    assert (m.youngs_modulus, m.yield_stress, m.tangent_modulus, m.failure_strain) == (
        pan.youngs_modulus, pan.yield_stress, pan.tangent_modulus, pan.failure_strain)
    assert m.youngs_modulus == 20.77 and m.failure_strain == 0.726
    assert (c.contact.fs, c.contact.fd, c.contact.dc) == (1.0, 0.7, 100.0)
    assert c.contact.mode == "frictional"
    assert c.network.cell == [100.0, 100.0] and c.network.diameter == 0.6
    assert c.network.orientation == "isotropic" and c.network.n_fibres == cf.PAPER_N_FIBRES
    assert c.test.failure is True and c.test.load == "tension"
    assert c.deposition.mode == "sequential"


def test_defaults_follow_the_procedures_records():
    c = CaseConfig()
    dep = c.to_deposition_options()
    assert dep == DepositionOptions()
    ten = c.to_tensile_options()
    ref = TensileOptions()
    for name in TensileOptions.model_fields:
        if name == "snapshot_strains":
            assert set(ref.snapshot_strains) <= set(ten.snapshot_strains)
        else:
            assert getattr(ten, name) == getattr(ref, name), name


def test_the_option_records_are_the_configuration_sections():
    """One definition per value: the procedures' records extend the configuration's
    sections and add only the other sections they need (no field of their own)."""
    assert issubclass(DepositionOptions, cf.DepositionConfig)
    assert issubclass(TensileOptions, cf.TestConfig)
    assert set(DepositionOptions.model_fields) - set(cf.DepositionConfig.model_fields) \
        == {"contact"}
    assert set(TensileOptions.model_fields) - set(cf.TestConfig.model_fields) \
        == {"contact", "bonds", "section"}
    for rec, sec in ((DepositionOptions, cf.DepositionConfig), (TensileOptions, cf.TestConfig)):
        for name, info in sec.model_fields.items():
            assert rec.model_fields[name].default == info.default, name


def test_config_is_frozen():
    c = CaseConfig()
    with pytest.raises(Exception):  # noqa: B017 - pydantic's frozen error
        c.test.max_strain = 2.0  # type: ignore[misc]


def test_paper_case_1_and_smoke():
    c1 = CaseConfig.paper_case(1)
    assert c1.test.failure is False and c1.test.max_strain == 1.2
    assert CaseConfig.paper_case(2) == CaseConfig()
    s = CaseConfig.smoke()
    assert s.network.n_fibres == 4 and s.network.cell == [40.0, 40.0]
    with pytest.raises(ConfigError):
        CaseConfig.paper_case(3)


# ----------------------------------------------------------------------------- unknown keys
@pytest.mark.parametrize("data, path", [
    ({"colour": 1}, "colour"),
    ({"network": {"n_fibre": 3}}, "network.n_fibre"),
    ({"network": {"diameter": {"dist": "lognormal", "mean": 0.6, "std": 0.1, "sd": 1}}},
     "network.diameter.sd"),
    ({"test": {"velocty": 1.0}}, "test.velocty"),
    ({"output": {"vtk": 3}}, "output.vtk"),
])
def test_unknown_keys_are_rejected_and_named(data, path):
    msg = _err(data=data)
    assert f"{path}: unknown key" in msg
    assert "allowed keys" in msg


def test_message_names_field_value_and_allowed():
    msg = _err({"test.velocity": -1})
    assert "test.velocity = -1: must be > 0" in msg
    msg = _err({"test.load": "pull"})
    assert "test.load = 'pull'" in msg and "'tension'" in msg and "'shear'" in msg


def test_all_problems_reported_one_line_each():
    msg = _err(data={"test": {"velocity": -1, "load": 3}, "network": {"seed": -2},
                     "material": {"poisson": 0.7}})
    lines = [ln.strip() for ln in msg.splitlines()[1:]]
    assert len(lines) == 4
    assert any(ln.startswith("test.velocity = -1") for ln in lines)
    assert any(ln.startswith("test.load = 3") for ln in lines)
    assert any(ln.startswith("network.seed = -2") for ln in lines)
    assert any(ln.startswith("material.poisson = 0.7") for ln in lines)


# ----------------------------------------------------------------------------- physical checks
@pytest.mark.parametrize("overrides, expected", [
    ({"network.diameter": 0.0}, "network.diameter = 0"),
    ({"network.diameter": -0.6}, "network.diameter = -0.6: must be > 0"),
    ({"network.diameter": {"dist": "lognormal", "mean": -1.0, "std": 0.1}},
     "network.diameter.mean = -1"),
    ({"material.tangent_modulus": 25.0}, "material.tangent_modulus = 25: must be >= 0 and < youngs_modulus"),
    ({"material.failure_strain": 0.01}, "material.failure_strain = 0.01: must be > the yield strain"),
    ({"material.youngs_modulus": 0}, "material.youngs_modulus = 0: must be > 0"),
    ({"material.poisson": 0.5}, "material.poisson = 0.5: must be >= 0 and < 0.5"),
    ({"material.hardening_table": [[0.1, 0.46307], [0.5, 0.6]]},
     "material.hardening_table"),
    ({"network.element_length": 60.0}, "network.element_length = 60: must be < min(cell)/2"),
    ({"network.cell": [100.0, 10.0], "network.element_length": 6.0},
     "network.element_length = 6: must be < min(cell)/2 = 5"),
    ({"network.plane_spacing": 0.3}, "network.plane_spacing = 0.3: must be >= the fibre diameter"),
    ({"network.cell": [0.0, 100.0]}, "network.cell[0] = 0: must be > 0"),
    ({"network.cell": [100.0]}, "network.cell"),
    ({"network.seed": -1}, "network.seed = -1: must be >= 0"),
    ({"network.n_fibres": 0}, "network.n_fibres = 0: must be >= 1"),
    ({"network.n_fibres": 2.5}, "network.n_fibres = 2.5: must be an integer"),
    ({"test.velocity": 0.0}, "test.velocity = 0: must be > 0"),
    ({"test.strain_rate": -0.1}, "test.strain_rate = -0.1: must be > 0"),
    ({"deposition.velocity": -5}, "deposition.velocity = -5: must be > 0"),
    ({"test.target_dt": 0.0}, "test.target_dt = 0: must be > 0"),
    ({"deposition.target_dt": -1e-3}, "deposition.target_dt = -0.001: must be > 0"),
    ({"test.ramp_strain": 2.0}, "test.ramp_strain = 2: must be < max_strain"),
    ({"test.safety": 1.5}, "test.safety = 1.5: must be <= 1"),
    ({"contact.fd": 1.5}, "contact.fd = 1.5: must be <= fs"),
    ({"contact.penalty_scale": 0}, "contact.penalty_scale = 0: must be > 0"),
    ({"section.n_rings": 0}, "section.n_rings = 0: must be >= 1"),
    ({"network.waviness_amplitude": 1.0, "network.waviness_wavelength": 2.0},
     "network.waviness_wavelength = 2: must be >= 4 × element_length"),
    ({"network.orientation": {"dist": "von_mises", "angle_deg": 0.0, "kappa": -1.0}},
     "network.orientation.kappa = -1"),
    ({"network.orientation": {"dist": "table", "angles_deg": [0.0, 90.0], "weights": [1.0]}},
     "network.orientation.weights"),
    ({"network.orientation": {"dist": "spiral"}}, "network.orientation"),
    ({"network.orientation": "aligned"}, "network.orientation"),
    ({"material.failure_strain": "none"}, "test.failure = true: needs material.failure_strain"),
    ({"test.snapshot_strains": [0.0, -0.5]}, "test.snapshot_strains[1] = -0.5"),
    ({"output.vtk_frames": -1}, "output.vtk_frames = -1: must be >= 0"),
    ({"test.failure": 1}, "test.failure = 1: must be true or false"),
    ({"test.max_strain": float("nan")}, "test.max_strain = nan: must be a finite number"),
])
def test_physical_checks(overrides, expected):
    assert expected in _err(overrides)


def test_exactly_one_amount_of_fibre():
    msg = _err(data={"network": {"n_fibres": 10, "length_density": 0.1}})
    assert "n_fibres / length_density / basis_weight" in msg and "exactly one" in msg
    msg = _err(data={"network": {"n_fibres": "none"}})
    assert "exactly one" in msg
    # giving a density in a file drops the default n_fibres
    c = config_from_dict({"network": {"basis_weight": 0.05}})
    assert c.network.n_fibres is None and c.network.basis_weight == 0.05


def test_elastic_material_and_hardening_table_from_file():
    c = config_from_dict({"material": {"yield_stress": math.inf}, "test": {"failure": False}})
    assert c.to_materials()[0].is_elastic
    c = config_from_dict({"material": {"hardening_table": [[0.0, 0.46307], [0.5, 0.6]]}})
    m = c.to_materials()[0]
    assert m.tangent_modulus is None and m.hardening_table[1] == (0.5, 0.6)
    msg = _err(data={"material": {"hardening_table": [[0.0, 0.46307], [0.5, 0.6]],
                                  "tangent_modulus": 0.1}})
    assert "material.tangent_modulus" in msg and "not both" in msg


# ----------------------------------------------------------------------------- overrides
def test_overrides_and_exclusive_groups():
    c = apply_overrides(CaseConfig(), {"network.n_fibres": 12, "test.velocity": 5.0,
                                       "contact.mode": "bonded", "name": "x"})
    assert c.network.n_fibres == 12 and c.test.velocity == 5.0 and c.contact.mode == "bonded"
    assert CaseConfig().network.n_fibres == cf.PAPER_N_FIBRES  # original unchanged
    c = apply_overrides(CaseConfig(), {"network.length_density": 0.2})
    assert c.network.n_fibres is None and c.network.length_density == 0.2
    c = apply_overrides(c, {"network.n_fibres": 5})
    assert c.network.length_density is None
    c = apply_overrides(CaseConfig(), {"material.hardening_table": [[0.0, 0.46307], [1.0, 0.6]]})
    assert c.material.tangent_modulus is None
    c = apply_overrides(CaseConfig(), {"network.n_fibres": np.int64(7),
                                       "network.cell": np.array([50.0, 60.0])})
    assert c.network.n_fibres == 7 and c.network.cell == [50.0, 60.0]
    c = apply_overrides(CaseConfig(), {"network.plane_spacing": 1.0})
    c = apply_overrides(c, {"network.plane_spacing": "none"})
    assert c.network.plane_spacing is None


_ONE_OF_THEM = "network.n_fibres / length_density / basis_weight = "


@pytest.mark.parametrize("overrides", [
    {"network.length_density": 0.2, "network.n_fibres": 5},
    {"network.n_fibres": 5, "network.length_density": 0.2},
    {"network.basis_weight": 0.05, "network.length_density": 0.2},
])
def test_two_amount_overrides_are_the_files_error_whatever_the_order(overrides):
    msg = _err(overrides)
    assert _ONE_OF_THEM in msg and "exactly one of them" in msg
    # the same message as both keys in a file
    file_msg = _err(data={"network": {k.split(".")[1]: v for k, v in overrides.items()}})
    assert msg.splitlines()[1:] == file_msg.splitlines()[1:]
    assert "not both" in _err({"material.hardening_table": [[0.0, 0.46307], [1.0, 0.6]],
                               "material.tangent_modulus": 0.1})


def test_combine_overrides_user_keys_win_over_smoke():
    smoke = cf.SMOKE_OVERRIDES
    c = apply_overrides(CaseConfig(), cf.combine_overrides(smoke, {"network.n_fibres": 7}))
    assert c.network.n_fibres == 7 and c.network.cell == [40.0, 40.0]
    # the user's amount key replaces smoke's n_fibres, in whichever order it comes
    over = cf.combine_overrides(smoke, {"network.length_density": 0.2})
    assert "network.n_fibres" not in over
    c = apply_overrides(CaseConfig(), over)
    assert c.network.n_fibres is None and c.network.length_density == 0.2
    # two amount keys of the user stay an error, also with smoke
    with pytest.raises(ConfigError, match="exactly one of them"):
        apply_overrides(CaseConfig(), cf.combine_overrides(
            smoke, {"network.length_density": 0.2, "network.n_fibres": 5}))
    assert cf.combine_overrides(smoke, {}) == smoke
    assert list(cf.combine_overrides({"a": 1, "b": 2}, {"a": 3})) == ["b", "a"]
    # an amount key switched off ("none") is no amount given: smoke's n_fibres stays
    for off in ("none", None):
        c = apply_overrides(CaseConfig(), cf.combine_overrides(
            smoke, {"network.length_density": off}))
        assert c.network.n_fibres == smoke["network.n_fibres"], off


def test_wrong_orientation_string_lists_every_form():
    for bad in ("random", "Isotropic"):
        msg = _err({"network.orientation": bad})
        assert f"network.orientation = {bad!r}" in msg
        for form in ("'isotropic'", "dist = 'von_mises'", "dist = 'table'", "dist = 'fixed'"):
            assert form in msg, (form, msg)
    assert msg.splitlines()[1].split(": ", 1)[1] == \
        _err({"network.orientation": 3}).splitlines()[1].split(": ", 1)[1]


def test_init_template_names_every_orientation_form():
    text = cf.default_config_text()
    lines = text.splitlines()
    i = next(j for j, ln in enumerate(lines) if ln.startswith("orientation = "))
    comment = lines[i - 1] + lines[i]
    for form in ('"isotropic"', 'dist = "von_mises"', 'dist = "table"', 'dist = "fixed"'):
        assert form in comment, form
    assert cf.loads_config(text) == CaseConfig()


@pytest.mark.parametrize("overrides, expected", [
    ({"network.nfibres": 3}, "override network.nfibres: unknown key"),
    ({"netwrk.n_fibres": 3}, "netwrk is not a known table"),
    ({"network.diameter.mean": 1.0}, "network.diameter = 0.6 is not a table"),
    ({"": 1}, "override key"),
    ({"network..seed": 1}, "override key"),
])
def test_bad_override_keys(overrides, expected):
    assert expected in _err(overrides)


@pytest.mark.parametrize("text, key, value", [
    ("network.n_fibres=12", "network.n_fibres", 12),
    ("test.velocity = 2.5", "test.velocity", 2.5),
    ("test.failure=false", "test.failure", False),
    ("test.load=shear", "test.load", "shear"),
    ("network.cell=[50, 60]", "network.cell", [50, 60]),
    ('network.diameter={dist="lognormal", mean=0.6, std=0.1}', "network.diameter",
     {"dist": "lognormal", "mean": 0.6, "std": 0.1}),
    ("name=my case", "name", "my case"),
])
def test_parse_override(text, key, value):
    assert cf.parse_override(text) == (key, value)


def test_parse_override_needs_equals():
    with pytest.raises(ConfigError, match="key=value"):
        cf.parse_override("network.n_fibres")


# ----------------------------------------------------------------------------- TOML I/O
def _custom_config() -> CaseConfig:
    return apply_overrides(CaseConfig(), {
        "name": "custom",
        "network.diameter": {"dist": "lognormal", "mean": 0.5, "std": 0.1},
        "network.orientation": {"dist": "von_mises", "angle_deg": 30.0, "kappa": 3.0},
        "network.plane_spacing": 1.2,
        "network.basis_weight": 0.05,
        "material.hardening_table": [[0.0, 0.46307], [0.3, 0.5], [0.7, 0.59]],
        "material.failure_strain": "none",
        "test.failure": False,
        "test.target_dt": 2e-4,
        "test.load": "biaxial",
        "section.shear_factor": 0.85,
        "output.checkpoint_every_us": 0.5,
        "output.vtk_frames": 0,
    })


@pytest.mark.parametrize("make", [CaseConfig, CaseConfig.smoke, _custom_config,
                                  lambda: CaseConfig.paper_case(1)])
def test_dump_load_round_trip(tmp_path, make):
    cfg = make()
    p = tmp_path / "case.toml"
    cf.dump_config(cfg, p)
    assert cf.load_config(p) == cfg
    text = p.read_text(encoding="utf-8")
    assert "[network]" in text and "[output]" in text
    # every field is written out
    for sec in ("network", "material", "section", "contact", "junctions", "deposition", "test",
                "output"):
        for key in type(getattr(cfg, sec)).model_fields:
            assert f"\n{key} = " in text or f"\n[{sec}.{key}]\n" in text, (sec, key)
    assert list(tmp_path.iterdir()) == [p]  # atomic: no temporary file left


def test_table_orientation_round_trip():
    cfg = apply_overrides(CaseConfig(), {"network.orientation": {
        "dist": "table", "angles_deg": [0.0, 90.0], "weights": [3.0, 1.0], "mode": "histogram"}})
    assert cf.loads_config(cf.dumps_config(cfg)) == cfg
    assert cfg.network.orientation.angles == (0.0, math.pi / 2)


def test_default_template_is_commented_and_loads_to_defaults():
    text = cf.default_config_text()
    assert cf.loads_config(text) == CaseConfig()
    assert "GPa" in text and "µm" in text and "m/s" in text and "seed paper" in text
    assert sum(ln.lstrip().startswith("#") for ln in text.splitlines()) > 10
    smoke = CaseConfig.smoke()
    assert cf.loads_config(cf.default_config_text(smoke)) == smoke


def test_load_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        cf.load_config(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="is a directory"):
        cf.load_config(tmp_path)
    p = tmp_path / "bad.toml"
    p.write_text("[network\nn_fibres = 3\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="TOML syntax error"):
        cf.load_config(p)
    p.write_bytes(b"name = \"\xff\xfe\"\n")
    with pytest.raises(ConfigError, match="UTF-8"):
        cf.load_config(p)
    p.write_text("[test]\nvelocity = -1\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"test\.velocity = -1: must be > 0") as ei:
        cf.load_config(p)
    assert "bad.toml" in str(ei.value)


def test_material_block_of_fit_is_a_valid_config():
    from fibredyn.fit import fit_bilinear, synthetic_curve

    res = fit_bilinear(*synthetic_curve(pan_table1(), n=120))
    for which in ("bilinear", "piecewise"):
        c = cf.loads_config(res.to_toml_block(which))
        assert c.material.youngs_modulus == pytest.approx(20.77, rel=0.01)


# ----------------------------------------------------------------------------- conversions
def test_conversions():
    c = apply_overrides(CaseConfig.smoke(), {
        "network.orientation": {"dist": "von_mises", "angle_deg": 90.0, "kappa": 50.0}})
    assert c.network.orientation.mean_angle == pytest.approx(math.pi / 2)
    net = c.generate_network()
    assert net.n_fibres == 4 and tuple(net.cell) == (40.0, 40.0)
    assert np.all(np.abs(np.diff(net.points[net.fibre_ptr[0]:net.fibre_ptr[1], 0])) < 2.1)
    t = c.to_tensile_options()
    assert set(c.test.snapshot_strains) <= set(t.snapshot_strains)
    assert len(t.snapshot_strains) >= c.output.vtk_frames
    assert t.contact.fs == c.contact.fs and t.section.n_rings == c.section.n_rings
    assert c.to_deposition_options().contact.dc == c.contact.dc
    frames = c.frame_strains()
    assert len(frames) == c.output.vtk_frames and frames[0] == 0.0
    assert frames[-1] < c.test.max_strain


def test_generation_errors_become_config_errors():
    # a lognormal draw can exceed an explicit plane spacing that passes the mean check
    c = apply_overrides(CaseConfig.smoke(), {
        "network.diameter": {"dist": "lognormal", "mean": 0.6, "std": 0.3},
        "network.plane_spacing": 0.6, "network.n_fibres": 30})
    with pytest.raises(ConfigError, match="network: plane_spacing"):
        c.generate_network()


# ----------------------------------------------------------------------------- property-based
_SECTION_KEYS = {name: list(type(getattr(CaseConfig(), name)).model_fields)
                 for name in ("network", "material", "section", "contact", "junctions",
                              "deposition", "test", "output")}

_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**20, 10**20),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
    st.sampled_from(["none", "isotropic", "lognormal", "tension", "bonded", "von_mises"]),
)
_values = st.recursive(
    _scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.sampled_from(["dist", "mean", "std", "kappa", "angle_deg",
                                         "angles_deg", "weights", "mode", "x"]),
                        inner, max_size=4)),
    max_leaves=8,
)


@st.composite
def _config_dicts(draw):
    data = {}
    for sec, keys in _SECTION_KEYS.items():
        if draw(st.booleans()):
            table = {}
            for k in draw(st.lists(st.sampled_from(keys + ["bogus"]), max_size=4,
                                   unique=True)):
                table[k] = draw(_values)
            data[sec] = table if draw(st.integers(0, 9)) else draw(_values)
    if draw(st.booleans()):
        data[draw(st.sampled_from(["name", "extra"]))] = draw(_values)
    return data


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_config_dicts())
def test_random_dicts_give_config_or_config_error(data):
    try:
        cfg = config_from_dict(data)
    except ConfigError as exc:
        msg = str(exc)
        assert msg.startswith("invalid configuration") or "must be a table" in msg
        assert "Traceback" not in msg
        return
    assert isinstance(cfg, CaseConfig)
    # a valid config round-trips through TOML
    assert cf.loads_config(cf.dumps_config(cfg)) == cfg


_TEMPLATE = cf.default_config_text(CaseConfig.smoke())


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_malformed_toml_gives_config_or_config_error(data):
    text = _TEMPLATE
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 12)))
        ins = data.draw(st.text(alphabet=string.printable + "µ\x00[]{}=\"'", max_size=6))
        text = text[:i] + ins + text[j:]
    try:
        cfg = cf.loads_config(text)
    except ConfigError:
        return
    assert isinstance(cfg, CaseConfig)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text_gives_config_or_config_error(text):
    try:
        cf.loads_config(text)
    except ConfigError:
        pass


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(
    st.one_of(st.sampled_from([f"{s}.{k}" for s, ks in _SECTION_KEYS.items() for k in ks]),
              st.text(max_size=12)),
    _values, max_size=3))
def test_random_overrides_give_config_or_config_error(overrides):
    try:
        cfg = apply_overrides(CaseConfig.smoke(), overrides)
    except ConfigError:
        return
    assert isinstance(cfg, CaseConfig)


_FIELD_KEYS = [f"{s}.{k}" for s, ks in _SECTION_KEYS.items() for k in ks]


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(_FIELD_KEYS), _values)
def test_random_value_for_each_field(key, value):
    try:
        cfg = apply_overrides(CaseConfig(), {key: value})
    except ConfigError as exc:
        assert key.split(".")[0] in str(exc)  # the message names the section at least
        return
    assert isinstance(cfg, CaseConfig)


def test_override_none_keeps_an_allowed_none_value():
    """--set contact.mode=none is the allowed mode "none" (no contact), while "none"
    still switches an optional value off."""
    from fibredyn.config import CaseConfig, apply_overrides

    cfg = apply_overrides(CaseConfig(), {"contact.mode": "none", "test.velocity": "none"})
    assert cfg.contact.mode == "none"
    assert cfg.test.velocity is None


def test_records_take_numpy_values_and_name_moved_options():
    """The Python API's NumPy arrays and scalars are accepted by the records; options
    that moved into ``contact`` say so; ``replace`` validates."""
    from fibredyn.contact.settings import Friction
    from fibredyn.network.generate import generate_network

    net = generate_network(cell=np.array([40.0, 40.0]), n_fibres=np.int64(3), seed=1)
    assert net.n_fibres == 3 and tuple(net.cell) == (40.0, 40.0)
    t = TensileOptions(origin=np.array([0.0, 0.0]), direction=np.int64(90),
                       snapshot_strains=np.array([0.0, 0.5]))
    assert t.origin == [0.0, 0.0] and t.direction == 90 and t.snapshot_strains == [0.0, 0.5]
    with pytest.raises(ValueError, match=r"test.friction = .*moved into contact"):
        TensileOptions(friction=Friction())
    with pytest.raises(ValueError, match=r"deposition.contact_settings = .*moved into contact"):
        DepositionOptions(contact_settings={})
    with pytest.raises(ValueError, match=r"test.velocity = -1: must be > 0"):
        TensileOptions().replace(velocity=-1.0)
    assert TensileOptions().replace(max_strain=1.0).max_strain == 1.0


# ----------------------------------------------------------------------------- units in errors
@pytest.mark.parametrize("overrides, expected", [
    ({"network.diameter": -0.6}, "network.diameter = -0.6: must be > 0 µm"),
    ({"network.diameter": "thin"}, "network.diameter = 'thin': must be a number (in µm)"),
    ({"network.diameter": {"dist": "lognormal", "mean": -1.0, "std": 0.1}},
     "network.diameter.mean = -1: must be > 0 µm"),
    ({"network.cell": [0.0, 100.0]}, "network.cell[0] = 0: must be > 0 µm"),
    ({"test.velocity": -5}, "test.velocity = -5: must be > 0 m/s"),
    ({"test.strain_rate": -1}, "test.strain_rate = -1: must be > 0 /µs"),
    ({"test.target_dt": 0.0}, "test.target_dt = 0: must be > 0 µs"),
    ({"deposition.velocity": -5}, "deposition.velocity = -5: must be > 0 m/s"),
    ({"deposition.end_block_force": -1.0}, "deposition.end_block_force = -1: must be >= 0 mN"),
    ({"contact.dc": -1.0}, "contact.dc = -1: must be >= 0 µs/µm"),
    ({"contact.work_of_adhesion_J_per_m2": -1.0},
     "contact.work_of_adhesion_J_per_m2 = -1: must be >= 0 J/m²"),
    ({"output.checkpoint_every_us": 0.0}, "output.checkpoint_every_us = 0: must be > 0 µs"),
    ({"junctions.bending_strength": -1.0}, "junctions.bending_strength = -1: must be > 0 mN·µm"),
])
def test_a_number_out_of_its_fields_rule_is_reported_with_the_fields_unit(overrides, expected):
    lines = [ln.strip() for ln in _err(overrides).splitlines()[1:]]
    assert expected in lines


@pytest.mark.parametrize("overrides, expected", [
    ({"test.safety": 1.5}, "test.safety = 1.5: must be <= 1"),  # dimensionless: no unit
    ({"network.seed": -1}, "network.seed = -1: must be >= 0"),
    ({"contact.penalty_scale": 0}, "contact.penalty_scale = 0: must be > 0"),
])
def test_a_dimensionless_field_gets_no_unit(overrides, expected):
    lines = [ln.strip() for ln in _err(overrides).splitlines()[1:]]
    assert expected in lines


def test_units_in_errors_of_records_built_directly_and_of_kernel_arguments():
    from fibredyn.contact.beam_contact import BeamContact

    with pytest.raises(ConfigError) as ei:
        TensileOptions(velocity=-5.0, damping=-1.0, safety=2.0)
    assert str(ei.value) == ("test.velocity = -5: must be > 0 m/s; test.damping = -1: must be "
                             ">= 0 /µs; test.safety = 2: must be <= 1")
    with pytest.raises(ValueError, match=r"^contact\.adhesion_range = -1: must be > 0 µm$"):
        BeamContact(adhesion_range=-1.0)


def test_the_unit_of_a_field():
    from typing import Annotated

    from pydantic import Field

    from fibredyn.network.spec import NetworkConfig
    from fibredyn.procedures.tensile import TestConfig
    from fibredyn.schema import PosFloat, Section, field_unit, unit_in_text

    assert unit_in_text("target beam element length, µm") == "µm"
    assert unit_in_text("µm, or {dist = \"lognormal\", mean = 0.6}") == "µm"
    assert unit_in_text("frame speed, m/s (= µm/µs); overrides strain_rate") == "m/s"
    assert unit_in_text("exponential decay DC, µs/µm (= s/m)") == "µs/µm"
    assert unit_in_text("an end pushed up by more than this (mN, see end_block)") == "mN"
    assert unit_in_text("µm of fibre per µm² of cell") == ""  # 1/µm: not stated
    assert unit_in_text("stop at this engineering strain") == ""
    assert field_unit(NetworkConfig, "element_length") == "µm"
    assert field_unit(TestConfig, "strain_rate") == "1/µs"
    assert field_unit(TestConfig, "max_strain") == ""

    class Probe(Section):
        table = "probe"
        pull: PosFloat = Field(default=1.0, description="the pull, mN",
                               json_schema_extra={"unit": "nJ"})  # explicit unit wins
        wait_us: PosFloat = 1.0
        ratio: Annotated[float, Field(ge=0, le=1)] = 0.5

    assert [field_unit(Probe, n) for n in ("pull", "wait_us", "ratio")] == ["nJ", "µs", ""]
    with pytest.raises(ConfigError) as ei:
        Probe(pull=0.0, wait_us=-1.0, ratio=2.0)
    assert str(ei.value) == ("probe.pull = 0: must be > 0 nJ; probe.wait_us = -1: must be > 0 "
                             "µs; probe.ratio = 2: must be <= 1")


def test_the_real_valued_fields_without_a_unit_are_the_dimensionless_ones():
    """Every real number of the main tables states its unit (a new field must too), but
    for these dimensionless ones and the listed gaps."""
    from fibredyn.config import MaterialConfig
    from fibredyn.contact.settings import ContactConfig
    from fibredyn.network.spec import NetworkConfig
    from fibredyn.procedures.deposit import DepositionConfig
    from fibredyn.procedures.tensile import TestConfig
    from fibredyn.schema import fields_without_unit

    dimensionless = {
        NetworkConfig: set(),
        TestConfig: {"max_strain", "ramp_strain", "safety", "snapshot_strains"},
        DepositionConfig: {"rest_tolerance", "penalty_scale", "safety", "wake_relative",
                           "local_damping"},
        ContactConfig: {"fs", "fd", "penalty_scale", "damping_ratio", "tangential_ratio",
                        "plane_damping_ratio", "plane_tangential_ratio"},
        MaterialConfig: {"poisson", "failure_strain"},
    }
    #: units not yet stated by their field's description (network/spec.py, tensile.py)
    gaps = {NetworkConfig: {"length_density"},  # 1/µm (µm of fibre per µm² of cell)
            TestConfig: {"direction"}}  # an angle in degrees, or "x" / "z"
    for record, expected in dimensionless.items():
        assert set(fields_without_unit(record)) == expected | gaps.get(record, set()), record
