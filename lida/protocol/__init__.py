"""The wire contract's tools: the test vectors, the parameters' tables of PROTOCOL.md, and
`lida conformance`, which runs a replacement module against the contract."""
