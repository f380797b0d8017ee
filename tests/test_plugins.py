"""core/plugins.py: one loader policy for every plugin kind."""

import pytest

from core.plugins import ClassLoader, PluginError


def make_loader() -> ClassLoader:
    loader = ClassLoader("nav2_core::Controller", "controller")
    loader.register("nav2_regulated_pure_pursuit_controller::RegulatedPurePursuitController", dict)
    loader.stand_in("nav2_mppi_controller::MPPIController",
                    "nav2_regulated_pure_pursuit_controller::RegulatedPurePursuitController")
    loader.stand_in("nav2_rotation_shim_controller::RotationShimController", None)
    return loader


def test_provided_type_in_either_spelling():
    loader = make_loader()
    for spelling in ("nav2_regulated_pure_pursuit_controller::RegulatedPurePursuitController",
                     "nav2_regulated_pure_pursuit_controller/RegulatedPurePursuitController"):
        loaded = loader.load(spelling, "p.yaml:3")
        assert loaded.factory is dict and not loaded.stand_in and loaded.warning == ""


def test_known_nav2_type_is_stood_in_for_with_a_warning():
    loaded = make_loader().load("nav2_mppi_controller::MPPIController", "p.yaml:7: controller_server.FollowPath.plugin")
    assert loaded.factory is dict and loaded.stand_in
    assert loaded.warning == ("p.yaml:7: controller_server.FollowPath.plugin: nav2_mppi_controller::MPPIController "
                              "is not available in navlab; nav2_regulated_pure_pursuit_controller::"
                              "RegulatedPurePursuitController runs in its place with its defaults")


def test_known_type_without_a_stand_in_is_left_out():
    loaded = make_loader().load("nav2_rotation_shim_controller/RotationShimController", "p.yaml:9")
    assert loaded.factory is None and loaded.provided is None and "is left out" in loaded.warning


def test_unknown_type_names_place_type_and_known_ones():
    with pytest.raises(PluginError) as err:
        make_loader().load("nav2_mppi_controler::MPPIController", "p.yaml:7: controller_server.FollowPath.plugin")
    text = str(err.value)
    assert text.startswith("p.yaml:7: controller_server.FollowPath.plugin: unknown controller plugin type "
                           "'nav2_mppi_controler::MPPIController' (did you mean 'nav2_mppi_controller::MPPIController'?)")
    assert "navlab provides nav2_regulated_pure_pursuit_controller::RegulatedPurePursuitController" in text


def test_stand_in_must_be_registered():
    loader = ClassLoader("nav2_core::GlobalPlanner", "planner")
    with pytest.raises(KeyError):
        loader.stand_in("nav2_smac_planner::SmacPlanner2D", "nav2_navfn_planner::NavfnPlanner")
