# opponent: random among actions that do not walk into flames or a certain blast (filtered random baseline)
name: safe_random                # opponent kind; one of static | random | simple | safe_random
