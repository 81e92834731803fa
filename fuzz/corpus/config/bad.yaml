plant:
  mass_kg: -1
controller:
  scheme: bogus
