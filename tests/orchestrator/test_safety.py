"""Untrusted archives and XML: path traversal, absolute paths, entity expansion."""

from __future__ import annotations

import zipfile

import pytest
from _ssp_helpers import component, write_ssd

from orchestrator.errors import FmuError, SspError
from orchestrator.fmu import read_description
from orchestrator.safety import parse_xml, safe_extract
from orchestrator.ssp import read_ssp

BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
]>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  version="1.0" name="&lol3;"><ssd:System name="s"/></ssd:SystemStructureDescription>
"""


def _zip(path, members):
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    return path


@pytest.mark.parametrize("member", ["../evil.txt", "a/../../evil.txt", "/tmp/evil.txt", "C:/evil.txt"])
def test_archive_members_escaping_the_directory_are_refused(tmp_path, member):
    archive = _zip(tmp_path / "bad.ssp", {"SystemStructure.ssd": "x", member: "boom"})
    with pytest.raises(SspError, match="refusing to extract"):
        safe_extract(archive, tmp_path / "out")
    assert not (tmp_path / "out").exists() and not (tmp_path / "evil.txt").exists()
    with pytest.raises(SspError, match=r"bad\.ssp: archive member .* refusing to extract"):
        read_ssp(archive)


def test_fmu_with_traversal_member_is_refused_before_extraction(tmp_path):
    fmu = _zip(tmp_path / "Evil.fmu", {"modelDescription.xml": "<x/>", "../../evil.so": "boom"})
    with pytest.raises(FmuError, match=r"component 'c': .*Evil\.fmu: archive member '\.\./\.\./evil\.so'"):
        read_description(fmu, component="c")


def test_entity_definitions_are_refused_not_expanded(tmp_path):
    (tmp_path / "SystemStructure.ssd").write_text(BILLION_LAUGHS, encoding="utf-8")
    with pytest.raises(SspError, match=r"SystemStructure\.ssd:1: XML declares entities"):
        read_ssp(tmp_path)


def test_external_entity_is_not_resolved(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET", encoding="utf-8")
    doc = tmp_path / "x.xml"
    doc.write_text(f'<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY s SYSTEM "file://{secret}">]>\n<r>&s;</r>\n',
                   encoding="utf-8")
    with pytest.raises(SspError, match="entities"):
        parse_xml(doc)


def test_plain_xml_parses_with_line_numbers(tmp_path):
    path = write_ssd(tmp_path, [component("c", "C.fmu", [])])
    root = parse_xml(path).getroot()
    assert root.sourceline == 2
