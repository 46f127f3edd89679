"""`lida certs`: what it issues, and the access control it generates from mind.toml.

The routers enforce the rules (tests/e2e/test_secure_mesh.py runs them); here the rules
themselves are read against the graph: each module may publish only its own keys, subscribe
only to what it consumes, and the recorder and the observer publish nothing.
"""

from __future__ import annotations

import json
import stat
import subprocess
import sys

from cryptography import x509
from cryptography.x509.oid import NameOID

from lida.deploy.certs import OBSERVER_CN, ROUTER_CN, access_control
from services.runtime.shell import subscribed_keys
from services.runtime.wiring import wiring
from tests.support.procs import ROOT

LIDA = [sys.executable, "-m", "lida.cli"]


def _cert(path):  # noqa: ANN001, ANN202
    return x509.load_pem_x509_certificate(path.read_bytes())


def _cn(cert: x509.Certificate) -> str:
    return cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value


def _grants(acl: dict, subject: str) -> dict[tuple[str, str], set[str]]:
    """(flow, message) -> key expressions granted to `subject`."""
    policy = next(p for p in acl["policies"] if p["subjects"] == [subject])
    rules = {r["id"]: r for r in acl["rules"]}
    granted: dict[tuple[str, str], set[str]] = {}
    for rule in (rules[i] for i in policy["rules"]):
        for flow in rule["flows"]:
            for message in rule["messages"]:
                granted.setdefault((flow, message), set()).update(rule["key_exprs"])
    return granted


def test_it_issues_one_certificate_per_process_signed_by_one_ca_with_private_keys(tmp_path):
    done = subprocess.run([*LIDA, "certs", str(tmp_path), "--address", "10.1.2.3", "--address", "sim.lab"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    ca = _cert(tmp_path / "ca.pem")
    mind = wiring()
    for name in mind.processes:
        cert = _cert(tmp_path / f"{name}.pem")
        assert _cn(cert) == name
        cert.verify_directly_issued_by(ca)
        assert stat.S_IMODE((tmp_path / f"{name}.key").stat().st_mode) == 0o600
    assert _cn(_cert(tmp_path / "observer.pem")) == OBSERVER_CN
    router = _cert(tmp_path / "router.pem")
    assert _cn(router) == ROUTER_CN
    names = router.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert {str(ip) for ip in names.get_values_for_type(x509.IPAddress)} == {"127.0.0.1", "10.1.2.3"}
    assert set(names.get_values_for_type(x509.DNSName)) == {"localhost", "sim.lab"}
    assert json.loads((tmp_path / "access_control.json5").read_text()) == access_control(mind)
    # Again on the same folder: the CA is kept, so certificates issued before and after verify together.
    again = subprocess.run([*LIDA, "certs", str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    _cert(tmp_path / "sms.pem").verify_directly_issued_by(ca)


def test_each_module_may_publish_only_its_own_keys_and_subscribe_only_to_what_it_consumes():
    mind = wiring()
    acl = access_control(mind)
    assert acl["enabled"] and acl["default_permission"] == "deny"
    for name in mind.names:
        granted = _grants(acl, name)
        assert granted[("ingress", "put")] == {f"lida/*/{name}/**"}
        assert granted[("ingress", "liveliness_token")] == {f"lida/*/alive/{name}", f"lida/*/done/{name}"}
        consumed = {f"lida/*/{k}" for p in ("lockstep", "realtime") for k in subscribed_keys(mind, name, p)}
        assert granted[("ingress", "declare_subscriber")] == consumed
        assert granted[("egress", "put")] == consumed
        assert ("ingress", "delete") not in granted and ("ingress", "query") not in granted
    assert _grants(acl, "sim")[("ingress", "declare_subscriber")] == {"lida/*/sms/step"}


def test_the_recorder_and_the_observer_subscribe_and_never_publish():
    acl = access_control(wiring())
    for subject in ("recorder", "observer"):
        granted = _grants(acl, subject)
        assert ("ingress", "put") not in granted and ("ingress", "delete") not in granted
        assert granted[("ingress", "declare_subscriber")] == {"lida/**"}
        assert granted[("egress", "put")] == {"lida/**"}
    assert _grants(acl, "recorder")[("ingress", "liveliness_token")] == {"lida/*/alive/recorder",
                                                                          "lida/*/done/recorder"}
    assert ("ingress", "liveliness_token") not in _grants(acl, "observer")
    subjects = {s["id"]: s["cert_common_names"] for s in acl["subjects"]}
    assert subjects["observer"] == [OBSERVER_CN] and subjects["routers"] == [ROUTER_CN]


def test_a_bad_mind_file_is_named(tmp_path):
    bad = tmp_path / "mind.toml"
    bad.write_text("[modules.x]\nnonsense = 1\n")
    done = subprocess.run([*LIDA, "certs", str(tmp_path / "c"), "--mind", str(bad)], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2 and str(bad) in done.stderr, done.stderr
