# opponent: always Stop (the paper's Static opponent)
name: static                # opponent kind; one of static | random | simple | safe_random
