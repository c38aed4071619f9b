"""One colour per controller, for every figure of the project (the report's, a pareto run's
front.png): a reader who learns that the GA's gains are blue finds them blue everywhere.

The colours are the Okabe-Ito palette, which stays distinguishable for colour-blind readers
and in greyscale print. No matplotlib here: figure modules import it, this module does not.
"""

# The controllers under the names the reports give them; a preset by its file name maps to
# the same colour (PRESET_NAMES).
CONTROLLER_COLOURS = {
    'GA-SMC': '#0072B2',            # blue: the GA's gains, whatever objective tuned them
    'Table 2': '#E69F00',           # orange: the paper's printed GA gains
    'Conventional SMC': '#009E73',  # bluish green
    'Fuzzy-SMC': '#CC79A7',         # reddish purple
}
PRESET_NAMES = {'table2': 'Table 2', 'conventional_smc': 'Conventional SMC',
                'fuzzy_smc': 'Fuzzy-SMC'}
# Lines and points that belong to no controller: a front, the individuals of a search.
FRONT_COLOUR = '#56B4E9'     # sky blue: the GA's front, a lighter shade of its gains' colour
OTHER_COLOUR = '#555555'


def colour(controller):
    """The colour of a controller by its report name ('GA-SMC (deployment)' is GA-SMC's),
    or by its preset name ('fuzzy_smc'); OTHER_COLOUR for any other."""
    name = PRESET_NAMES.get(controller, controller)
    if name.startswith('GA-SMC'):
        name = 'GA-SMC'
    return CONTROLLER_COLOURS.get(name, OTHER_COLOUR)
