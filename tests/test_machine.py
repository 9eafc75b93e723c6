"""The CPU model in the machine line every run records (tag ``ideas.machine``), read from /proc/cpuinfo."""

from ideas.machine import cpu_model

CPUINFO = """processor\t: 0
vendor_id\t: AuthenticAMD
model name\t: AMD EPYC 9R14 96-Core Processor
flags\t\t: fpu avx2

processor\t: 1
model name\t: AMD EPYC 9R14 96-Core Processor
"""


def test_the_cpu_model_is_the_first_model_name_of_cpuinfo(tmp_path):
    path = tmp_path / "cpuinfo"
    path.write_text(CPUINFO)
    assert cpu_model(path) == "AMD EPYC 9R14 96-Core Processor"


def test_without_a_model_name_the_cpu_model_falls_back_to_the_platform(tmp_path):
    path = tmp_path / "cpuinfo"
    path.write_text("processor\t: 0\nmodel name\t:\n")
    assert cpu_model(path) and cpu_model(path) == cpu_model(tmp_path / "absent")
