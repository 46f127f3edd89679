"""`lida certs DIR`: the secure profile's certificates, one per process, and its access control.

Each process of the mind shows its own certificate, whose common name is the process's name
(`sim`, `sms`, ..., `recorder`), so the routers can hold each to what it owns: a module may
publish only on its own keys (`lida/<agent>/<module>/**`, its `alive/` and `done/` tokens) and
subscribe only to what it consumes in `mind.toml`; the recorder and the observer subscribe and
never publish (the recorder's tokens aside, which the start-up barrier and the end need).
Default deny. The access control is generated from `mind.toml` (`access_control`), by the router
itself at start (`python -m lida.deploy.router CONFIG --mind mind.toml`), so it never drifts from
the graph. Certificates are made with the `cryptography` package: EC P-256, SHA-256.
"""

from __future__ import annotations

import datetime
import ipaddress
import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from services.runtime.paths import ROOT
from services.runtime.shell import subscribed_keys
from services.runtime.wiring import RECORDER, Wiring

ROUTER_CN = "lida-router"
OBSERVER_CN = "lida-observer"
CA_CN = "lida-ca"
DAYS = 825
#: Every message kind Zenoh's access control filters (the routers' link to each other passes them all).
ALL_MESSAGES = ["put", "delete", "declare_subscriber", "query", "declare_queryable", "reply",
                "liveliness_token", "liveliness_query", "declare_liveliness_subscriber"]
TOKENS = ["lida/*/alive/*", "lida/*/done/*"]


# ----- access control ----------------------------------------------------------------------
def _rule(rule_id: str, flow: str, messages: list[str], keys: Iterable[str]) -> dict[str, Any]:
    return {"id": rule_id, "permission": "allow", "flows": [flow], "messages": messages, "key_exprs": sorted(keys)}


def _module_rules(mind: Wiring, name: str) -> list[dict[str, Any]]:
    """What module `name` may say (its keys and tokens) and hear (what it consumes, in either pacing)."""
    own = [f"lida/*/{name}/**"]
    consumed = {f"lida/*/{key}" for pacing in ("lockstep", "realtime") for key in subscribed_keys(mind, name, pacing)}
    tokens = [f"lida/*/alive/{name}", f"lida/*/done/{name}"]
    return [
        _rule(f"{name}-publishes", "ingress", ["put"], own),
        _rule(f"{name}-tokens", "ingress", ["liveliness_token"], tokens),
        _rule(f"{name}-subscribes", "ingress", ["declare_subscriber"], consumed),
        _rule(f"{name}-watches", "ingress", ["declare_liveliness_subscriber", "liveliness_query"], TOKENS),
        _rule(f"{name}-receives", "egress", ["put"], consumed),
        _rule(f"{name}-sees", "egress", ["liveliness_token"], TOKENS),
        # Which subscriptions there are, so that its publishers send to them: the recorder's and an observer's
        # are on lida/**, which a rule on its own keys alone would not pass (Zenoh matches the declared key).
        _rule(f"{name}-is-heard", "egress", ["declare_subscriber"], ["lida/**"]),
    ]


def _listener_rules(name: str, tokens: list[str]) -> list[dict[str, Any]]:
    """A process that subscribes to the whole mind and publishes nothing (the recorder, an observer)."""
    rules = [
        _rule(f"{name}-subscribes", "ingress", ["declare_subscriber", "declare_liveliness_subscriber",
                                                 "liveliness_query"], ["lida/**"]),
        _rule(f"{name}-receives", "egress", ["put", "liveliness_token"], ["lida/**"]),
    ]
    if tokens:
        rules.append(_rule(f"{name}-tokens", "ingress", ["liveliness_token"], tokens))
    return rules


def access_control(mind: Wiring) -> dict[str, Any]:
    """The routers' `access_control` section for `mind`: default deny, one policy per certificate's common name."""
    rules, subjects, policies = [], [], []

    def grant(subject: str, common_names: list[str], granted: list[dict[str, Any]]) -> None:
        rules.extend(granted)
        subjects.append({"id": subject, "cert_common_names": common_names})
        policies.append({"rules": [r["id"] for r in granted], "subjects": [subject]})

    grant("routers", [ROUTER_CN], [_rule("routers-in", "ingress", ALL_MESSAGES, ["lida/**"]),
                                   _rule("routers-out", "egress", ALL_MESSAGES, ["lida/**"])])
    for name in mind.names:
        grant(name, [name], _module_rules(mind, name))
    if RECORDER in mind.processes:
        grant(RECORDER, [RECORDER], _listener_rules(RECORDER, [f"lida/*/alive/{RECORDER}", f"lida/*/done/{RECORDER}"]))
    grant("observer", [OBSERVER_CN], _listener_rules("observer", []))
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


# ----- certificates --------------------------------------------------------------------------
def _key() -> ec.EllipticCurvePrivateKey:
    return ec.generate_private_key(ec.SECP256R1())


def _name(common_name: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name)])


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    data = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as out:
        out.write(data)
    os.chmod(path, 0o600)


def _write_cert(path: Path, cert: x509.Certificate) -> None:
    path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    os.chmod(path, 0o644)


def _ca(folder: Path, days: int) -> tuple[x509.Certificate, ec.EllipticCurvePrivateKey]:
    """The folder's CA, made if it has none (kept otherwise: certificates issued again stay valid together)."""
    cert_path, key_path = folder / "ca.pem", folder / "ca.key"
    if cert_path.is_file() and key_path.is_file():
        key = serialization.load_pem_private_key(key_path.read_bytes(), password=None)
        if not isinstance(key, ec.EllipticCurvePrivateKey):
            raise ValueError(f"{key_path}: not an EC private key")
        return x509.load_pem_x509_certificate(cert_path.read_bytes()), key
    key = _key()
    now = datetime.datetime.now(datetime.UTC)
    cert = (
        x509.CertificateBuilder().subject_name(_name(CA_CN)).issuer_name(_name(CA_CN)).public_key(key.public_key())
        .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
        .add_extension(x509.KeyUsage(digital_signature=False, content_commitment=False, key_encipherment=False,
                                     data_encipherment=False, key_agreement=False, key_cert_sign=True, crl_sign=True,
                                     encipher_only=False, decipher_only=False), critical=True)
        .sign(key, hashes.SHA256())
    )
    _write_key(key_path, key)
    _write_cert(cert_path, cert)
    return cert, key


def _alt_name(address: str) -> x509.GeneralName:
    try:
        return x509.IPAddress(ipaddress.ip_address(address))
    except ValueError:
        return x509.DNSName(address)


def issue(folder: Path, file_name: str, common_name: str, ca: tuple[x509.Certificate, ec.EllipticCurvePrivateKey],
          days: int, addresses: list[str] | None = None) -> None:
    """Write `file_name`.pem and .key: `common_name`'s certificate signed by `ca` (a server's too, given addresses)."""
    ca_cert, ca_key = ca
    key = _key()
    now = datetime.datetime.now(datetime.UTC)
    usages = [ExtendedKeyUsageOID.CLIENT_AUTH] + ([ExtendedKeyUsageOID.SERVER_AUTH] if addresses is not None else [])
    builder = (
        x509.CertificateBuilder().subject_name(_name(common_name)).issuer_name(ca_cert.subject)
        .public_key(key.public_key()).serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5)).not_valid_after(now + datetime.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.KeyUsage(digital_signature=True, content_commitment=False, key_encipherment=False,
                                     data_encipherment=False, key_agreement=False, key_cert_sign=False, crl_sign=False,
                                     encipher_only=False, decipher_only=False), critical=True)
        .add_extension(x509.ExtendedKeyUsage(usages), critical=False)
    )
    if addresses is not None:
        names = [_alt_name(a) for a in dict.fromkeys(["localhost", "127.0.0.1", *addresses])]
        builder = builder.add_extension(x509.SubjectAlternativeName(names), critical=False)
    _write_key(folder / f"{file_name}.key", key)
    _write_cert(folder / f"{file_name}.pem", builder.sign(ca_key, hashes.SHA256()))


def make(folder: Path, mind: Wiring, addresses: list[str], days: int = DAYS) -> list[str]:
    """A CA (kept if there), the routers' certificate, one per process of `mind` and an observer's; the files' stems."""
    folder.mkdir(parents=True, exist_ok=True)
    ca = _ca(folder, days)
    issue(folder, "router", ROUTER_CN, ca, days, addresses)
    for name in mind.processes:
        issue(folder, name, name, ca, days)
    issue(folder, "observer", OBSERVER_CN, ca, days)
    (folder / "access_control.json5").write_text(json.dumps(access_control(mind), indent=2) + "\n")
    return ["ca", "router", *mind.processes, "observer"]


SECURE_PROFILE = ROOT / "deploy" / "secure"


def profile(name: str, folder: Path, certs: Path, port: int, extra: str = "") -> Path:
    """A copy in `folder` of deploy/secure/`name` naming `certs` and listening or connecting on loopback `port`
    (`extra`: json5 entries added to its top level); its path."""
    text = (SECURE_PROFILE / name).read_text().replace("deploy/secure/certs", str(certs)).replace("7447", str(port))
    if extra:
        text = text[: text.rindex("}")] + extra + "\n}\n"
    path = folder / name
    path.write_text(text)
    return path


def tls_client(port: int, folder: Path, stem: str) -> Any:
    """A Zenoh client config of the router on loopback `port`, showing `folder`/`stem`.pem (the harness's,
    a flooding peer's: processes of the mind read deploy/secure/client.json5 instead)."""
    import zenoh  # noqa: PLC0415 - only the tools that open a session need it

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([f"tls/127.0.0.1:{port}"]))
    conf.insert_json5("connect/timeout_ms", "30000")
    conf.insert_json5("transport/link/tls", json.dumps({
        "root_ca_certificate": str(folder / "ca.pem"), "connect_certificate": str(folder / f"{stem}.pem"),
        "connect_private_key": str(folder / f"{stem}.key"), "enable_mtls": True}))
    return conf
