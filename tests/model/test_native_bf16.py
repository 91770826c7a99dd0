"""model/precision.py: on a CPU without bfloat16 units torch emulates bf16, and saying so is one
warning line with the measured cost; a CPU with the units hears nothing."""

from __future__ import annotations

import logging

import pytest
import torch

from ablate.model import precision


@pytest.mark.parametrize(("avx512_bf16", "amx", "native"), [(False, False, False), (True, False, True),
                                                            (False, True, True)])
def test_native_bf16_means_avx512_bf16_or_amx(monkeypatch, avx512_bf16, amx, native):
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: avx512_bf16)
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: amx)
    assert precision.native_bf16() is native


def test_emulated_bf16_is_one_warning_line_with_its_measured_cost(monkeypatch, caplog):
    monkeypatch.setattr(precision, "native_bf16", lambda: False)
    with caplog.at_level(logging.WARNING, logger="ablate"):
        precision.warn_where_emulated("precision=bf16")
    (record,) = caplog.records
    message = record.getMessage()
    assert record.levelno == logging.WARNING and "\n" not in message
    assert message.startswith("precision=bf16: this CPU has no bfloat16 units (AVX512-BF16 or AMX)")
    assert "x slower than float32" in message and "(99th percentile) from float32's" in message


def test_a_cpu_with_bfloat16_units_gets_no_warning(monkeypatch, caplog):
    monkeypatch.setattr(precision, "native_bf16", lambda: True)
    with caplog.at_level(logging.WARNING, logger="ablate"):
        precision.warn_where_emulated("precision=bf16")
    assert caplog.records == []
