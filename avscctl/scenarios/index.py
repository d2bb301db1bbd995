"""The built-in scenarios' names and one-line descriptions, as data.

``avscctl list`` and `avscctl.scenarios.scenario_names` read this without
building a scenario (which imports python-control, scipy and matplotlib).
It is a copy of what `avscctl.scenarios.SCENARIOS` builds, in thesis order;
``tests/test_cli.py`` fails, printing the new table, when the two differ.
"""

__all__ = ["DESCRIPTIONS"]

#: Name -> description, in thesis order (chapters 2-4, then 5).
DESCRIPTIONS = {
    'third-order-decoupled':
        'third-order plant, decoupled backstepping (ch. 2)',
    'cstr-decoupled':
        'CSTR, decoupled backstepping (ch. 2)',
    'third-order-coupled':
        'third-order plant, coupled backstepping (ch. 3)',
    'cstr-coupled':
        'CSTR, coupled backstepping (ch. 3)',
    'cstr-coupled-large-gains':
        'CSTR, coupled backstepping with large gains (ch. 3)',
    'cstr-coupled-integral':
        'CSTR, coupled backstepping with integral action (ch. 3)',
    'third-order-dsc':
        'third-order plant, dynamic surface control (ch. 4)',
    'cstr-dsc':
        'CSTR, dynamic surface control (ch. 4)',
    'cstr-dsc-integral':
        'CSTR, dynamic surface control with integral action (ch. 4)',
    'cstr-dsc-output':
        'CSTR, DSC from y alone through a high-gain observer',
    'cstr-decoupled-output':
        'CSTR, decoupled backstepping from y alone (observer)',
    'cstr-coupled-output':
        'CSTR, coupled backstepping from y alone (observer)',
    'third-order-dsc-output':
        'third-order plant, DSC from y alone (observer)',
    'third-order-decoupled-output':
        'third-order plant, decoupled backstepping from y alone (observer)',
    'third-order-coupled-output':
        'third-order plant, coupled backstepping from y alone (observer)',
    'cstr-dsc-integral-output':
        'CSTR, DSC with integral action from y alone (observer)',
    'shaft-open-loop':
        'shafting N = 2, open loop u = 30',
    'shaft-pi':
        'shafting N = 2, PI speed governor (2 rad/s, 60 deg)',
    'shaft-decoupled':
        'shafting N = 2, decoupled backstepping, full-weight networks',
    'shaft-decoupled-avsc':
        'shafting N = 2, decoupled backstepping, one-parameter AVSC',
    'shaft-dsc':
        'shafting N = 2, DSC, full-weight networks',
    'shaft-dsc-avsc':
        'shafting N = 2, DSC, one-parameter AVSC',
    'shaft4-open-loop':
        'shafting N = 4, open loop u = 30',
    'shaft4-pi':
        'shafting N = 4, PI speed governor',
    'shaft4-dsc':
        'shafting N = 4, DSC, full-weight networks',
    'shaft8-open-loop':
        'shafting N = 8, open loop u = 28.6 (the steady torque)',
    'shaft8-pi':
        'shafting N = 8, PI speed governor',
    'shaft8-dsc':
        'shafting N = 8, DSC on the 2-mass reduction',
    'shaft16-open-loop':
        'shafting N = 16, open loop u = 28.6 (the steady torque)',
    'shaft16-pi':
        'shafting N = 16, PI speed governor',
    'shaft16-dsc':
        'shafting N = 16, DSC on the 2-mass reduction',
}
