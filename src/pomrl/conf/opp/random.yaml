# opponent: uniform over the 6 actions
name: random                # opponent kind; one of static | random | simple | safe_random
