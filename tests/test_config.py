"""CAFConfig: one section per component, every value's type and range checked in one place
before anything is allocated, dotted variant keys, and caftrack 0.1's flat keys refused with a
hint to the new one."""

from __future__ import annotations

import pytest

from caftrack.classifiers.catalog import CLASSIFIERS, REFINERS
from caftrack.cli import main
from caftrack.foundation.errors import ConfigError
from caftrack.registry import parse
from caftrack.tracking.config import LOOP_SECTIONS, RENAMED, CAFConfig, field_names, section_classes

CLIP = "data/clips/CarDark-100"

#: values that passed caftrack 0.1's validation and then crashed, hung, allocated tens of GB or
#: ran on nonsense (each as its new dotted key)
BAD = [
    "caf[autoencoder.init_positives=0]",
    "caf[particles.num_particles=1000000000]",
    "caf[fusion.eps=1e300]",
    "caf[particles.transition_std=(1e300,1e300,1,1,1,1)]",
    "caf-plus[scale.count=100001]",
    "caf-plus[scale.step=1e300]",
    "caf-plus[window.padding=1e6]",
    "caf-plus[window.template_area=1000000000000]",
    "caf[autoencoder.num_negatives=-1]",
    "caf[autoencoder.iterations=-1]",
    "caf[update.threshold=2]",
    "caf[autoencoder.negative_spread=-3]",
    "caf[fusion.top_fraction=1e-9]",
    "caf-plus[color.inner=-1]",
    "caf[autoencoder.negative_min_shift=10]",  # rejection sampling at 80 std: would never end
    "caf[particles.likelihood_sigma=nan]",
    "caf[motion.velocity=inf]",
    "caf[particles.num_particles=2.5]",
    "caf[fusion.rule=median]",
    "caf[fusion.weights=(1.0,0.0)]",
    "caf-gray[fusion.weights=(1.0,0.0,0.0)]",
    "caf[classifiers=(gray,gray)]",
    "caf[classifiers=()]",
    "caf[dcf.seed_fraction=0.5]",
]


@pytest.mark.parametrize("name", BAD)
def test_bad_values_are_one_line_config_errors(name):
    with pytest.raises(ConfigError) as ei:
        parse(name)
    msg = str(ei.value)
    assert "\n" not in msg and len(msg) < 300
    key = name[name.index("[") + 1:].split("=")[0]
    assert key.split(".")[-1] in msg or "classifiers" in msg  # the message names the field


@pytest.mark.parametrize("name", BAD[:8])
def test_the_cli_refuses_them_with_exit_2_before_tracking(name, tmp_path, capfd):
    out = tmp_path / "o.txt"
    assert main(["track", CLIP, "--tracker", name, "--out", str(out)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0] and not out.exists()


def test_ranges_are_declared_for_every_number():
    import dataclasses

    for cls in section_classes().values():
        for f in dataclasses.fields(cls):
            if isinstance(f.default, (int, float)) and not isinstance(f.default, bool):
                m = f.metadata
                assert m.get("hi") is not None, f"{cls.KEY}.{f.name} has no upper bound"


def test_each_classifier_owns_its_settings_and_the_loop_holds_none():
    """A classifier's (or refiner's) sections are declared in its own module or its folder, and
    tracking/config.py declares only the loop's (issue 30)."""
    owners = {**CLASSIFIERS, **REFINERS}
    for name, cls in owners.items():
        assert cls.sections, f"{name} declares no settings"
        own = cls.sections[0]
        assert own.__module__.rsplit(".", 1)[0] in cls.__module__ or own.__module__ == cls.__module__, name
        assert not own.__module__.startswith("caftrack.tracking"), name
    assert all(c.__module__ == "caftrack.tracking.config" for c in LOOP_SECTIONS)
    loop = {c.KEY for c in LOOP_SECTIONS}
    assert loop == {"particles", "motion", "fusion", "update", "recovery"}
    assert set(section_classes()) == loop | {s.KEY for c in owners.values() for s in c.sections}
    import caftrack.tracking.config as config

    declared = {v.KEY for v in vars(config).values() if isinstance(v, type) and hasattr(v, "KEY") and v.KEY}
    assert declared == loop


def test_a_config_is_immutable_and_compared_by_value():
    cfg = CAFConfig.plus()
    with pytest.raises(AttributeError, match="immutable"):
        cfg.seed = 3  # type: ignore[misc]
    assert cfg == CAFConfig.plus() and hash(cfg) == hash(CAFConfig.plus()) and cfg != CAFConfig()
    assert cfg.to_dict()["siamese"]["box_size"] is True and cfg.to_dict()["classifiers"] == cfg.classifiers
    with pytest.raises(AttributeError, match="no section 'siamse'"):
        cfg.siamse  # noqa: B018
    with pytest.raises(ConfigError, match="unknown parameter siamse"):
        CAFConfig(siamse={})


def test_messages_say_int_and_finite():
    with pytest.raises(ConfigError, match=r"particles.num_particles takes an int, got 'many'"):
        CAFConfig().replace(**{"particles.num_particles": "many"})
    with pytest.raises(ConfigError, match=r"particles.likelihood_sigma must be finite"):
        CAFConfig().replace(**{"particles.likelihood_sigma": float("inf")})
    with pytest.raises(ConfigError, match=r"motion.aspect_bound must be 0 \(off\) or in \[1, 100\]"):
        CAFConfig().replace(**{"motion.aspect_bound": 0.5})


def test_duplicated_key_is_refused():
    with pytest.raises(ConfigError, match="particles.num_particles is given twice"):
        parse("caf[particles.num_particles=600,particles.num_particles=700]")


@pytest.mark.parametrize("old", sorted(RENAMED))
def test_old_flat_keys_name_their_new_key(old):
    with pytest.raises(ConfigError) as ei:
        parse(f"caf[{old}=1]")
    assert f"is now {RENAMED[old]}" in str(ei.value)


def test_renamed_keys_point_at_real_keys():
    keys = set(field_names())
    assert {v for v in RENAMED.values() if not v.startswith("(")} <= keys


def test_dotted_and_keyword_forms_and_canonical_names():
    cfg = CAFConfig().replace(**{"particles.num_particles": 600}, motion__velocity=0.5, seed=2)
    assert cfg.particles.num_particles == 600 and cfg.motion.velocity == 0.5 and cfg.seed == 2
    assert cfg.value("motion.velocity") == 0.5
    # sections are frozen and validated on their own too
    with pytest.raises(ConfigError, match="unknown parameter motion.speed"):
        cfg.motion.replace(speed=1)
    with pytest.raises(dataclasses_error()):
        cfg.motion.velocity = 1.0  # type: ignore[misc]
    # canonical: keys sorted, values as the config holds them
    a = parse("caf-plus[motion.velocity=0,dcf.seed_fraction=0.2]")
    b = parse("caf-plus[dcf.seed_fraction=0.20,motion.velocity=0.0]")
    assert a.name == b.name == "caf-plus[dcf.seed_fraction=0.2,motion.velocity=0.0]"
    assert parse("caf-plus[classifiers=(gray,dcf,siamese)]").name == "caf-plus[classifiers=(gray,dcf,siamese)]"


def dataclasses_error():
    import dataclasses

    return dataclasses.FrozenInstanceError


def test_weights_folder_and_gray_only_weights(tmp_path, capfd):
    from safetensors.torch import save_file

    from caftrack.classifiers.autoencoder.weights import load_autoencoders

    assert main(["track", CLIP, "--frames", "3", "--tracker", f"caf[autoencoder.weights={tmp_path}]"]) == 2
    assert "is a folder, not a .safetensors file" in capfd.readouterr().err
    gray = {f"gray.{k}": v for k, v in load_autoencoders(None, ("gray",))["gray"].state_dict().items()}
    path = tmp_path / "gray.safetensors"
    save_file(gray, str(path))
    # weights trained with --channels gray serve caf-gray, and are refused (naming why) by caf
    assert main(["track", CLIP, "--frames", "3", "--tracker", "caf-gray", "--weights", str(path)]) == 0
    capfd.readouterr()
    assert main(["track", CLIP, "--frames", "3", "--tracker", "caf", "--weights", str(path)]) == 2
    assert "has no gradient network (it holds: gray)" in capfd.readouterr().err


def test_a_whole_section_is_a_dict_of_its_keys_checked_and_kept():
    """replace(section={...}) with dotted keys of the same section on top keeps the dict's values;
    an unknown key in it is a one-line ConfigError; a tracker name takes section.field keys only."""
    cfg = CAFConfig.plus().replace(siamese={"seed_fraction": 0.1}, **{"siamese.overlap": False})
    assert cfg.siamese.seed_fraction == 0.1 and cfg.siamese.overlap is False
    with pytest.raises(ConfigError, match="unknown parameter siamese.bogus; valid: siamese.runtime"):
        CAFConfig(siamese={"bogus": 1})
    with pytest.raises(ConfigError, match="siamese is a whole settings section; give its keys"):
        parse("caf-plus[siamese={'bogus':1}]")


def test_a_registration_that_does_not_fit_is_refused_and_leaves_nothing():
    from dataclasses import dataclass

    from caftrack.classifiers.base import Classifier, register_classifier
    from caftrack.foundation.settings import Section, setting

    @dataclass(frozen=True)
    class Clash(Section):
        KEY = "recovery"  # the loop's
        x: float = setting(1.0, 0.0, 2.0)

    @dataclass(frozen=True)
    class Twin(Section):
        KEY = "siamese"  # another classifier's, declared differently
        x: float = setting(1.0, 0.0, 2.0)

    class A(Classifier):
        sections = (Clash,)

    class B(Classifier):
        sections = (Twin,)

    class C(Classifier):
        shared = ("recovry",)

    for cls, needle in ((A, "a section of the tracking loop"), (B, "two classes declare settings section 'siamese'"),
                        (C, "names shared section 'recovry'")):
        with pytest.raises(ConfigError, match=needle):
            register_classifier("toy", cls)
        assert "toy" not in CLASSIFIERS
    assert CAFConfig.plus().siamese.box_size  # every config still made


def test_a_classifiers_settings_copy_and_pickle():
    import copy
    import pickle

    handed = CAFConfig.plus().settings_for(CLASSIFIERS["siamese"])
    for twin in (copy.deepcopy(handed), pickle.loads(pickle.dumps(handed))):
        assert twin.keys() == ("siamese", "recovery", "motion") and twin.siamese == handed.siamese
