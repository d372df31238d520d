# opponent: the reference rule-based SimpleAgent (rules.md §9.1), the paper's Rule-based opponent
name: simple                # opponent kind; one of static | random | simple | safe_random
