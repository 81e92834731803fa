plant:
 ? mass_kg: 41.0
