"""The report sections are typed records (slung_ctrl.verify.results): declared fields, strict
construction, and ``to_dict()`` exactly the JSON section (issue 14)."""

from __future__ import annotations

import dataclasses

import pytest

from slung_ctrl.verify.results import (CheckResult, LinearResult, MonteCarloResult, RegionResult, RunSettings,
                                       VerifyReport)

REGION = {"status": "not_certified", "certified": False, "required": {"load_angle": 0.1}, "box": {"load_angle": 0.0},
          "contains_required": False, "region_factor": 0.0, "rate": 0.0, "detail": "no certificate"}


def test_section_round_trips_and_omits_only_absent_optional_keys():
    r = RegionResult.from_mapping(REGION)
    assert r.to_dict() == REGION                       # optional fields (None) are not written
    full = {**REGION, "status": "certified", "certified": True, "P": [[1.0, 0.0], [0.0, 1.0]], "level": 1.0,
            "method": "ldi", "shell_attempt": {"status": "certified"}}
    assert RegionResult.from_mapping(full).to_dict() == full
    lin = {"points": {}, "separation": {}, "timing": None, "closed_loop_eigenvalues": [[-1.0, 0.0]]}
    assert LinearResult.from_mapping(lin).to_dict() == lin   # timing: always written, also when None
    assert MonteCarloResult.from_mapping({"inside": {"samples": 0, "failures": 0}}).to_dict() == {
        "inside": {"samples": 0, "failures": 0}}


def test_renamed_or_missing_key_fails_where_the_record_is_built():
    with pytest.raises(TypeError, match="region_facter"):
        RegionResult.from_mapping({**REGION, "region_facter": 1.0})
    with pytest.raises(TypeError, match="detail"):
        RegionResult.from_mapping({k: v for k, v in REGION.items() if k != "detail"})
    with pytest.raises(ValueError, match="status"):
        RegionResult.from_mapping({**REGION, "status": "pass"})


def test_sections_are_frozen_and_read_only():
    r = RegionResult.from_mapping(REGION)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.rate = 1.0
    with pytest.raises(TypeError):
        r.required["load_angle"] = 1.0                 # nested mappings are read-only views
    s = RunSettings(seed=1, quick=True, mc_samples=0, kernel=None, roa_budget=None, requirements={}, reference={},
                    controller={}, constants={})
    assert s.to_dict()["kernel"] is None and s.to_dict()["roa_budget"] is None


def test_report_takes_records_not_dicts():
    chk = CheckResult(id="a", status="pass", value=1.0, threshold=0.0, margin=1.0, required=True)
    with pytest.raises(TypeError, match="RegionResult"):
        VerifyReport(name="n", source="n.yaml", sha256="0" * 64, verdict="pass", checks=(chk,), region=REGION)
    rep = VerifyReport(name="n", source="n.yaml", sha256="0" * 64, verdict="pass", checks=(chk,),
                       region=RegionResult.from_mapping(REGION))
    d = rep.to_dict()
    assert d["region"] == REGION and d["monte_carlo"] == {} and d["linear"] == {} and d["settings"] == {}
