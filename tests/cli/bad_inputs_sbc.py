"""Bad-input rows of ``eorinfer sbc``: samplers the registry does not know (exit 2, key named).

Refused at configuration time, before the sky is simulated or any fit runs.
"""

CASES = [
    ("sbc-sampler-unknown", ["sbc", "--set", 'sbc.samplers=["polychord"]', "--out", "{out}"],
     "sbc.samplers = 'polychord' is not allowed: expected a sampler", None, {}),
    ("sbc-sampler-typo", ["config", "--set", 'sbc.samplers=["dynesty", "emce"]'],
     "(did you mean 'emcee'?)", None, {}),
    ("sbc-sampler-bad-path", ["sbc", "--set", 'sbc.samplers=["eorinfer:NoSuchSampler"]',
                              "--out", "{out}"], "has no 'NoSuchSampler'", None, {}),
    ("sbc-sampler-both", ["sbc", "--set", 'sbc.samplers=["both"]', "--out", "{out}"],
     "sbc.samplers = 'both'", None, {}),
    ("sbc-samplers-empty", ["sbc", "--set", "sbc.samplers=[]", "--out", "{out}"],
     "at least one sampler", None, {}),
]
